# hal/replay: recorded streams as a SampleSource (host only): a stdio reader over
# hal/semihost's parser, the one parser of the format.
add_library(bodyschema_hal_replay STATIC src/csv_replay_source.cpp)
add_library(bodyschema::hal_replay ALIAS bodyschema_hal_replay)
target_include_directories(bodyschema_hal_replay PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(bodyschema_hal_replay PUBLIC bodyschema::hal bodyschema::hal_semihost)
bodyschema_warnings(bodyschema_hal_replay)
