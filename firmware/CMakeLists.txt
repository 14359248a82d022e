# firmware/: the application (one main loop for every target) and one main per target.
# Host targets are added here; cross targets are added when a toolchain file is active.
add_library(bodyschema_app STATIC app/application.cpp)
add_library(bodyschema::app ALIAS bodyschema_app)
set_target_properties(bodyschema_app PROPERTIES EXPORT_NAME app)
target_include_directories(bodyschema_app PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
                                                 $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/bodyschema>)
target_link_libraries(bodyschema_app PUBLIC bodyschema::dsp bodyschema::hal)
target_compile_options(bodyschema_app PRIVATE ${BODYSCHEMA_DSP_WARNINGS} ${BODYSCHEMA_DSP_FLAGS})

if(CMAKE_CROSSCOMPILING)
  foreach(board mps2_an386 stm32f4)
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${board}/CMakeLists.txt)
      add_subdirectory(${board})
    endif()
  endforeach()
elseif(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/host/CMakeLists.txt)
  add_subdirectory(host)
  add_subdirectory(host_can)
  add_subdirectory(host_gpio)
endif()
