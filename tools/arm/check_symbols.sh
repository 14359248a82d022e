#!/usr/bin/env bash
# Fixed memory, proven from the linked images: no allocator, no exceptions, no RTTI.
#
#   tools/arm/check_symbols.sh IMAGE.elf...
#
# The images already fail to link if anything calls malloc & co. (hal/*/CMakeLists.txt
# wraps them and never defines the wrappers); this checks the symbol tables as well, so
# that a different allocator (_sbrk, operator new, __cxa_allocate_exception) or the C++
# exception and RTTI machinery (which allocate and unwind) cannot slip in unnoticed.
# Prints one line per image and exits 1 if any forbidden symbol is present.
set -uo pipefail
nm="${NM:-arm-none-eabi-nm}"
# Whole names (a symbol may contain these only as a word: malloc, _malloc_r, ...).
forbidden='^(malloc|calloc|realloc|free|_malloc_r|_calloc_r|_realloc_r|_free_r|memalign|_sbrk|_sbrk_r|sbrk|__wrap_malloc|__wrap_free|_Znwj|_Znaj|_ZdlPv|_ZdaPv|_ZdlPvj|_ZdaPvj|_ZnwjSt11align_val_t|_ZdlPvSt11align_val_t|__cxa_allocate_exception|__cxa_throw|__cxa_begin_catch|__gxx_personality_v0|__aeabi_unwind_cpp_pr[0-9]|_Unwind_.*|__cxa_guard_acquire|_ZTI.*|_ZTS.*|_ZTV.*type_info.*|__dynamic_cast|printf|sprintf|snprintf|vfprintf|_vfprintf_r|_svfprintf_r|puts|fopen|_fopen_r|__sinit|_impure_ptr)$'
status=0
[[ $# -gt 0 ]] || { echo "usage: $0 IMAGE.elf..." >&2; exit 2; }
for image in "$@"; do
  if [[ ! -f "$image" ]]; then
    echo "FAIL $image: not found; build it first" >&2
    status=1
    continue
  fi
  # Defined and undefined symbols alike (an undefined one would be a link error anyway).
  found=$("$nm" "$image" | awk '{print $NF}' | grep -E "$forbidden" | sort -u | tr '\n' ' ')
  if [[ -n "$found" ]]; then
    echo "FAIL $(basename "$image"): heap, exception, RTTI or stdio symbols linked: $found"
    status=1
  else
    echo "PASS $(basename "$image"): no malloc/free/_sbrk/operator new/exception/RTTI/stdio symbols ($("$nm" "$image" | wc -l) symbols checked)"
  fi
done
exit $status
