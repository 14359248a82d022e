// Counts every heap allocation made by the process: global operator new (all forms)
// is replaced, and malloc/calloc/realloc are wrapped at link time (-Wl,--wrap=...), so
// allocations from C code and from libraries linked statically are counted too.
#pragma once

#include <cstddef>

namespace bodyschema::test {

/// Allocations since the process started.
std::size_t allocation_count();

/// Counts allocations made while alive.
class AllocationScope {
 public:
  AllocationScope() : start_(allocation_count()) {}
  [[nodiscard]] std::size_t allocations() const { return allocation_count() - start_; }

 private:
  std::size_t start_;
};

}  // namespace bodyschema::test
