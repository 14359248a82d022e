// The few C and C++ runtime hooks a heap-free, exit-free image needs. Defining them here
// keeps newlib's versions (which pull in stdio, signals and malloc) out of the link.
#include <cstdint>

#include "hal/mps2_an386/board.hpp"
#include "hal/semihost/semihosting.hpp"
#include "hal/semihost/text_line.hpp"

namespace {

[[noreturn]] void fail(const char* what) {
  namespace board = bodyschema::hal::mps2_an386;
  bodyschema::hal::semihost::write_line(what);
  bodyschema::hal::semihost::exit(board::kExitCodeFault);
}

}  // namespace

extern "C" {

// Static destructors are registered through atexit() (-fno-use-cxa-atexit). main's
// return ends the program via semihosting, so they would never run: record nothing.
int atexit(void (*)()) { return 0; }

[[noreturn]] void abort() { fail("abort() called"); }

// newlib's assert() calls this; report where instead of printing through stdio.
[[noreturn]] void __assert_func(const char* file, int line, const char* function,
                                const char* expression) {
  bodyschema::hal::semihost::TextLine<200> text;
  text << "assertion failed: " << (expression != nullptr ? expression : "?") << " at "
       << (file != nullptr ? file : "?") << ':' << line << " in "
       << (function != nullptr ? function : "?");
  fail(text.c_str());
}

[[noreturn]] void __cxa_pure_virtual() { fail("pure virtual function called"); }

}  // extern "C"
