# Warning sets. Everything builds with -Wall -Wextra -Werror; the pure core adds the
# conversions and shadowing that bite on a 32-bit float MCU.
set(BODYSCHEMA_WARNINGS -Wall -Wextra -Wpedantic -Werror)
set(BODYSCHEMA_DSP_WARNINGS ${BODYSCHEMA_WARNINGS} -Wshadow -Wdouble-promotion -Wconversion -Wsign-conversion)

# The core is built for bare metal: no exceptions, no RTTI, on every target.
# -fno-math-errno: sqrt is never asked to set errno, so it compiles to the instruction.
# -fno-trapping-math: no FP traps are ever enabled; lets selects around a division
# vectorise. Neither flag changes a rounded result.
set(BODYSCHEMA_DSP_FLAGS -fno-exceptions -fno-rtti -fno-math-errno -fno-trapping-math)

function(bodyschema_warnings target)
  target_compile_options(${target} PRIVATE ${BODYSCHEMA_WARNINGS})
endfunction()
