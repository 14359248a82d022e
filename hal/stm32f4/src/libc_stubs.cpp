// The C and C++ runtime hooks a heap-free image needs (see hal/mps2_an386 for the
// semihosting twin): everything that would end the program parks the core instead.
extern "C" {

[[noreturn]] void bodyschema_halt() noexcept;

// Static destructors are registered through atexit() (-fno-use-cxa-atexit) and would
// never run on bare metal: record nothing.
int atexit(void (*)()) { return 0; }

[[noreturn]] void abort() { bodyschema_halt(); }

[[noreturn]] void __assert_func(const char*, int, const char*, const char*) { bodyschema_halt(); }

[[noreturn]] void __cxa_pure_virtual() { bodyschema_halt(); }

}  // extern "C"
