# Golden outputs of the host firmware on fixed scenarios (see check_golden.sh).
if(TARGET bodyschema)
  foreach(case "ia_avoid;3000" "ii_two_robots;20000")
    list(GET case 0 scenario)
    list(GET case 1 steps)
    add_test(NAME golden_${scenario}
      COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_golden.sh $<TARGET_FILE:bodyschema>
              ${CMAKE_CURRENT_SOURCE_DIR} ${scenario} ${steps})
    set_tests_properties(golden_${scenario} PROPERTIES LABELS "golden;integration" TIMEOUT 300)
  endforeach()
endif()
