# tools/vcan: running SocketCAN tests in user-mode Linux (uml-run.sh). The shim keeps
# the guest's vector registers intact on hosts with AVX-512 (uml_xstate_shim.cpp).
add_library(bodyschema_uml_shim MODULE uml_xstate_shim.cpp)
set_target_properties(bodyschema_uml_shim PROPERTIES PREFIX "" OUTPUT_NAME uml_xstate_shim)
target_link_libraries(bodyschema_uml_shim PRIVATE ${CMAKE_DL_LIBS})
# It is loaded into linux.uml, which has no sanitizer runtime: no sanitizer flags.
set_property(TARGET bodyschema_uml_shim PROPERTY COMPILE_OPTIONS -Wall -Wextra -Werror -fno-exceptions)
set_property(TARGET bodyschema_uml_shim PROPERTY LINK_OPTIONS "")
