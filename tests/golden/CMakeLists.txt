# Golden outputs of the host firmware on fixed scenarios (see check_golden.sh).
if(TARGET bodyschema)
  # The paper's method and ours (robust, the default) on the same scenarios.
  foreach(case "ia_avoid;3000;paper" "ii_two_robots;20000;paper" "ii_two_robots;20000;robust")
    list(GET case 0 scenario)
    list(GET case 1 steps)
    list(GET case 2 method)
    add_test(NAME golden_${scenario}_${method}
      COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_golden.sh $<TARGET_FILE:bodyschema>
              ${CMAKE_CURRENT_SOURCE_DIR} ${scenario} ${steps} ${method})
    set_tests_properties(golden_${scenario}_${method} PROPERTIES LABELS "golden;integration" TIMEOUT 300)
  endforeach()
endif()
