// uml_xstate_shim: LD_PRELOADed into linux.uml so user-mode Linux 6.1 keeps its guest
// processes' vector registers on hosts with AVX-512 (and AMX).
//
// Why: UML saves and restores a guest process's FPU state with
// ptrace(PTRACE_GETREGSET / PTRACE_SETREGSET, NT_X86_XSTATE) into a buffer sized for
// AVX (832 bytes). The host kernel answers GETREGSET with the first 832 bytes, but
// refuses SETREGSET unless the buffer is exactly the host's full XSAVE size (EFAULT), so
// the first guest process dies ("ptrace set fp regs failed, errno = 14", then "Attempted
// to kill init"). Faking an older host is not enough either: after each guest page fault
// UML restores the registers it saved, and anything it did not save (the upper halves
// of the vector registers, AVX-512 state) is lost, which breaks glibc's AVX2/EVEX
// string functions in the guest.
//
// What: this shim keeps, per traced process, the full XSAVE image from the last
// GETREGSET; UML sees its usual 832 bytes. On SETREGSET it lays UML's bytes over that
// image and sets the whole image, so the state UML does not know about is put back as
// it was saved. Everything else goes to the real ptrace(). The table is fixed size
// (kSlots processes, least recently used replaced; a new process starts from its own
// current state), and the shim allocates nothing.
//
// Harmless where UML's buffer already matches the host: SETREGSET with the full size is
// passed through unchanged.
#include <dlfcn.h>
#include <elf.h>
#include <sys/ptrace.h>
#include <sys/types.h>
#include <sys/uio.h>

#include <cstdarg>
#include <cstddef>
#include <cstring>

namespace {

using PtraceFn = long (*)(enum __ptrace_request, ...);

constexpr std::size_t kMaxXstate = 16384;  // AMX hosts need 11008 bytes
constexpr int kSlots = 128;

struct Slot {
  pid_t pid = 0;
  std::size_t size = 0;  // 0: empty
  unsigned long used = 0;
  alignas(64) unsigned char image[kMaxXstate];
};

Slot g_slots[kSlots];
unsigned long g_clock = 0;
PtraceFn g_real = nullptr;

PtraceFn real_ptrace() {
  if (g_real == nullptr) g_real = reinterpret_cast<PtraceFn>(dlsym(RTLD_NEXT, "ptrace"));
  return g_real;
}

Slot& slot_for(pid_t pid) {
  Slot* oldest = &g_slots[0];
  for (Slot& s : g_slots) {
    if (s.size != 0 && s.pid == pid) return s;
    if (s.used < oldest->used) oldest = &s;
  }
  oldest->pid = pid;
  oldest->size = 0;
  return *oldest;
}

long read_full(pid_t pid, Slot& s) {
  iovec iov{s.image, kMaxXstate};
  const long r = real_ptrace()(PTRACE_GETREGSET, pid, reinterpret_cast<void*>(NT_X86_XSTATE), &iov);
  s.size = r == 0 ? iov.iov_len : 0;
  s.used = ++g_clock;
  return r;
}

}  // namespace

extern "C" long ptrace(enum __ptrace_request request, ...) noexcept {
  va_list ap;
  va_start(ap, request);
  const pid_t pid = va_arg(ap, pid_t);
  void* addr = va_arg(ap, void*);
  void* data = va_arg(ap, void*);
  va_end(ap);
  const bool xstate = (request == PTRACE_GETREGSET || request == PTRACE_SETREGSET) &&
                      reinterpret_cast<unsigned long>(addr) == NT_X86_XSTATE && data != nullptr;
  if (!xstate) return real_ptrace()(request, pid, addr, data);

  auto* iov = static_cast<iovec*>(data);
  Slot& s = slot_for(pid);
  if (request == PTRACE_GETREGSET) {
    const long r = read_full(pid, s);
    if (r != 0) return r;
    const std::size_t n = iov->iov_len < s.size ? iov->iov_len : s.size;
    std::memcpy(iov->iov_base, s.image, n);
    iov->iov_len = n;
    return 0;
  }
  if (s.size == 0 && read_full(pid, s) != 0) return real_ptrace()(request, pid, addr, data);
  if (iov->iov_len >= s.size) return real_ptrace()(request, pid, addr, data);
  std::memcpy(s.image, iov->iov_base, iov->iov_len);
  iovec full{s.image, s.size};
  s.used = ++g_clock;
  return real_ptrace()(PTRACE_SETREGSET, pid, addr, &full);
}
