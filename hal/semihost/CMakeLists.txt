# hal/semihost: Arm semihosting as a backend, and the recorded-stream parser it feeds.
#
#   bodyschema::hal_semihost  text_line (TextLine/TextWriter), csv_stream_source
#                             (CsvStreamSource: the recorded CSV stream as a SampleSource,
#                             fixed buffers, any ByteReader); on Arm targets also
#                             semihosting (console, host files, command line, exit status)
#                             and HostFileReader.
#
# The parser and the text formatting are portable: hal/replay's CsvReplaySource is this
# parser over a stdio FILE, and the host tests (tests/target/) run it; only
# semihosting.cpp is Arm code. Added by hal/CMakeLists.txt (host and cross builds).
add_library(bodyschema_hal_semihost STATIC
  src/text_line.cpp
  src/csv_stream_source.cpp
)
if(CMAKE_CROSSCOMPILING)
  target_sources(bodyschema_hal_semihost PRIVATE src/semihosting.cpp)
endif()
add_library(bodyschema::hal_semihost ALIAS bodyschema_hal_semihost)
target_include_directories(bodyschema_hal_semihost PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(bodyschema_hal_semihost PUBLIC bodyschema::hal)
target_compile_features(bodyschema_hal_semihost PUBLIC cxx_std_20)
# The core's warnings (it runs on the MCU). Not its -fno-rtti: CsvStreamSource is
# polymorphic, and host code deriving from it (or UBSan's vptr check) needs its typeinfo;
# the cross toolchain turns RTTI and exceptions off for everything anyway.
target_compile_options(bodyschema_hal_semihost PRIVATE ${BODYSCHEMA_DSP_WARNINGS} -fno-exceptions)
