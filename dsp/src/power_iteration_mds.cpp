#include "dsp/power_iteration_mds.hpp"

#include <cmath>

#include "lag_kernels.hpp"

#if defined(__x86_64__)
#include <immintrin.h>
#endif

namespace bodyschema::dsp {

namespace {

// acc + a b, the product rounded and then the sum. On a 32-bit Arm FPU one VMLA, which is
// exactly that (not fused: VFMA is the fused one), so the same floats in one instruction.
[[gnu::always_inline]] inline float mul_add(float acc, float a, float b) {
#if defined(__ARM_FP) && !defined(__aarch64__)
  __asm__("vmla.f32 %0, %1, %2" : "+t"(acc) : "t"(a), "t"(b));
  return acc;
#else
  return acc + a * b;
#endif
}

float dot(const float* a, const float* b, std::size_t n) {
#if defined(__ARM_FP) && !defined(__aarch64__)
  if (n == 12) {
    // As multiply() below: both vectors in one VLDM each, 12 VMLAs from +0 in order.
    float s = 0.0f;
    __asm__ volatile(
        "vldmia %[a], {s0-s11}\n\t"
        "vldmia %[b], {s16-s27}\n\t"
        "vmla.f32 %[s], s0, s16\n\t"
        "vmla.f32 %[s], s1, s17\n\t"
        "vmla.f32 %[s], s2, s18\n\t"
        "vmla.f32 %[s], s3, s19\n\t"
        "vmla.f32 %[s], s4, s20\n\t"
        "vmla.f32 %[s], s5, s21\n\t"
        "vmla.f32 %[s], s6, s22\n\t"
        "vmla.f32 %[s], s7, s23\n\t"
        "vmla.f32 %[s], s8, s24\n\t"
        "vmla.f32 %[s], s9, s25\n\t"
        "vmla.f32 %[s], s10, s26\n\t"
        "vmla.f32 %[s], s11, s27\n\t"
        : [s] "+t"(s)
        : [a] "r"(a), [b] "r"(b)
        : "s0", "s1", "s2", "s3", "s4", "s5", "s6", "s7", "s8", "s9", "s10", "s11", "s16",
          "s17", "s18", "s19", "s20", "s21", "s22", "s23", "s24", "s25", "s26", "s27",
          "memory");
    return s;
  }
#endif
  float s = 0.0f;
  for (std::size_t i = 0; i < n; ++i) {
    s = mul_add(s, a[i], b[i]);
  }
  return s;
}

// x[i] -= c u[i] for i < n (VMLS rounds the product, then subtracts: the same floats).
void subtract_scaled(float* x, const float* u, float c, std::size_t n) {
#if defined(__ARM_FP) && !defined(__aarch64__)
  if (n == 12) {
    __asm__ volatile(
        "vldmia %[x], {s0-s11}\n\t"
        "vldmia %[u], {s16-s27}\n\t"
        "vmls.f32 s0, s16, %[c]\n\t"
        "vmls.f32 s1, s17, %[c]\n\t"
        "vmls.f32 s2, s18, %[c]\n\t"
        "vmls.f32 s3, s19, %[c]\n\t"
        "vmls.f32 s4, s20, %[c]\n\t"
        "vmls.f32 s5, s21, %[c]\n\t"
        "vmls.f32 s6, s22, %[c]\n\t"
        "vmls.f32 s7, s23, %[c]\n\t"
        "vmls.f32 s8, s24, %[c]\n\t"
        "vmls.f32 s9, s25, %[c]\n\t"
        "vmls.f32 s10, s26, %[c]\n\t"
        "vmls.f32 s11, s27, %[c]\n\t"
        "vstmia %[x], {s0-s11}\n\t"
        :
        : [x] "r"(x), [u] "r"(u), [c] "t"(c)
        : "s0", "s1", "s2", "s3", "s4", "s5", "s6", "s7", "s8", "s9", "s10", "s11", "s16",
          "s17", "s18", "s19", "s20", "s21", "s22", "s23", "s24", "s25", "s26", "s27",
          "memory");
    return;
  }
#endif
  for (std::size_t i = 0; i < n; ++i) {
    x[i] -= c * u[i];
  }
}

// to[i] = from[i] for i < n.
void copy_vector(float* to, const float* from, std::size_t n) {
#if defined(__ARM_FP) && !defined(__aarch64__)
  if (n == 12) {
    __asm__ volatile("vldmia %[f], {s0-s11}\n\tvstmia %[t], {s0-s11}"
                     :
                     : [t] "r"(to), [f] "r"(from)
                     : "s0", "s1", "s2", "s3", "s4", "s5", "s6", "s7", "s8", "s9", "s10",
                       "s11", "memory");
    return;
  }
#endif
  for (std::size_t i = 0; i < n; ++i) {
    to[i] = from[i];
  }
}

// x[i] *= c for i < n.
void scale(float* x, float c, std::size_t n) {
#if defined(__ARM_FP) && !defined(__aarch64__)
  if (n == 12) {
    __asm__ volatile(
        "vldmia %[x], {s0-s11}\n\t"
        "vmul.f32 s0, s0, %[c]\n\t"
        "vmul.f32 s1, s1, %[c]\n\t"
        "vmul.f32 s2, s2, %[c]\n\t"
        "vmul.f32 s3, s3, %[c]\n\t"
        "vmul.f32 s4, s4, %[c]\n\t"
        "vmul.f32 s5, s5, %[c]\n\t"
        "vmul.f32 s6, s6, %[c]\n\t"
        "vmul.f32 s7, s7, %[c]\n\t"
        "vmul.f32 s8, s8, %[c]\n\t"
        "vmul.f32 s9, s9, %[c]\n\t"
        "vmul.f32 s10, s10, %[c]\n\t"
        "vmul.f32 s11, s11, %[c]\n\t"
        "vstmia %[x], {s0-s11}\n\t"
        :
        : [x] "r"(x), [c] "t"(c)
        : "s0", "s1", "s2", "s3", "s4", "s5", "s6", "s7", "s8", "s9", "s10", "s11", "memory");
    return;
  }
#endif
  for (std::size_t i = 0; i < n; ++i) {
    x[i] *= c;
  }
}

// y[i] = dot(row i of b, v) for i < n, each row summed in increasing j from 0.0f exactly
// as dot() does (so the same floats), four rows at a time so that each v[j] is loaded
// once for four rows and the four sums stay in registers.
void multiply(const float* b, const float* v, std::size_t n, float* y) {
#if defined(__ARM_FP) && !defined(__aarch64__)
  if (n == 12) {
    // The paper's 12 sensors on a 32-bit Arm FPU: v held in s16-s27, each row loaded in
    // one VLDM and summed with 12 VMLAs from +0 in increasing j (the same floats as
    // below), 15 instructions a row against about 33.
    const float zero = 0.0f;
    __asm__ volatile(
        "vldmia %[v], {s16-s27}\n\t"
        ".rept 12\n\t"
        "vldmia %[b]!, {s0-s11}\n\t"
        "vmov.f32 s28, %[zero]\n\t"
        "vmla.f32 s28, s0, s16\n\t"
        "vmla.f32 s28, s1, s17\n\t"
        "vmla.f32 s28, s2, s18\n\t"
        "vmla.f32 s28, s3, s19\n\t"
        "vmla.f32 s28, s4, s20\n\t"
        "vmla.f32 s28, s5, s21\n\t"
        "vmla.f32 s28, s6, s22\n\t"
        "vmla.f32 s28, s7, s23\n\t"
        "vmla.f32 s28, s8, s24\n\t"
        "vmla.f32 s28, s9, s25\n\t"
        "vmla.f32 s28, s10, s26\n\t"
        "vmla.f32 s28, s11, s27\n\t"
        "vstmia %[y]!, {s28}\n\t"
        ".endr"
        : [b] "+r"(b), [y] "+r"(y)
        : [v] "r"(v), [zero] "t"(zero)
        : "s0", "s1", "s2", "s3", "s4", "s5", "s6", "s7", "s8", "s9", "s10", "s11", "s16",
          "s17", "s18", "s19", "s20", "s21", "s22", "s23", "s24", "s25", "s26", "s27", "s28",
          "memory");
    return;
  }
#endif
  std::size_t i = 0;
  for (; i + 4 <= n; i += 4) {
    const float* r0 = b + i * n;
    const float* r1 = r0 + n;
    const float* r2 = r1 + n;
    const float* r3 = r2 + n;
    float s0 = 0.0f;
    float s1 = 0.0f;
    float s2 = 0.0f;
    float s3 = 0.0f;
    for (std::size_t j = 0; j < n; ++j) {
      const float x = v[j];
      s0 = mul_add(s0, r0[j], x);
      s1 = mul_add(s1, r1[j], x);
      s2 = mul_add(s2, r2[j], x);
      s3 = mul_add(s3, r3[j], x);
    }
    y[i] = s0;
    y[i + 1] = s1;
    y[i + 2] = s2;
    y[i + 3] = s3;
  }
  for (; i < n; ++i) {
    y[i] = dot(b + i * n, v, n);
  }
}

// Double centring for n = 12 with everyone included on a 32-bit Arm FPU, the same floats
// as the C++ in double_centre (b = d d; s += d d is one VMLA, the product rounded first).
#if defined(__ARM_FP) && !defined(__aarch64__)
// b[j] = d[j]^2 for j < 12; returns the sum of the squares from +0 in increasing j.
float squares12(const float* d, float* b) {
  float s = 0.0f;
  __asm__ volatile(
        "vldmia %[d], {s0-s11}\n\t"
        "vmla.f32 %[s], s0, s0\n\t"
        "vmla.f32 %[s], s1, s1\n\t"
        "vmla.f32 %[s], s2, s2\n\t"
        "vmla.f32 %[s], s3, s3\n\t"
        "vmla.f32 %[s], s4, s4\n\t"
        "vmla.f32 %[s], s5, s5\n\t"
        "vmla.f32 %[s], s6, s6\n\t"
        "vmla.f32 %[s], s7, s7\n\t"
        "vmla.f32 %[s], s8, s8\n\t"
        "vmla.f32 %[s], s9, s9\n\t"
        "vmla.f32 %[s], s10, s10\n\t"
        "vmla.f32 %[s], s11, s11\n\t"
        "vmul.f32 s0, s0, s0\n\t"
        "vmul.f32 s1, s1, s1\n\t"
        "vmul.f32 s2, s2, s2\n\t"
        "vmul.f32 s3, s3, s3\n\t"
        "vmul.f32 s4, s4, s4\n\t"
        "vmul.f32 s5, s5, s5\n\t"
        "vmul.f32 s6, s6, s6\n\t"
        "vmul.f32 s7, s7, s7\n\t"
        "vmul.f32 s8, s8, s8\n\t"
        "vmul.f32 s9, s9, s9\n\t"
        "vmul.f32 s10, s10, s10\n\t"
        "vmul.f32 s11, s11, s11\n\t"
        "vstmia %[b], {s0-s11}\n\t"
      : [s] "+t"(s)
      : [d] "r"(d), [b] "r"(b)
      : "s0", "s1", "s2", "s3", "s4", "s5", "s6", "s7", "s8", "s9", "s10", "s11", "memory");
  return s;
}

// b[j] = -0.5 (((b[j] - mean_i) - mean[j]) + grand) for j < 12.
void centre_row12(float* b, const float* mean, float mean_i, float grand) {
  const float half = -0.5f;
  __asm__ volatile(
        "vldmia %[m], {s16-s27}\n\t"
        "vldmia %[b], {s0-s11}\n\t"
        "vsub.f32 s0, s0, %[ri]\n\t"
        "vsub.f32 s0, s0, s16\n\t"
        "vadd.f32 s0, s0, %[g]\n\t"
        "vmul.f32 s0, s0, %[h]\n\t"
        "vsub.f32 s1, s1, %[ri]\n\t"
        "vsub.f32 s1, s1, s17\n\t"
        "vadd.f32 s1, s1, %[g]\n\t"
        "vmul.f32 s1, s1, %[h]\n\t"
        "vsub.f32 s2, s2, %[ri]\n\t"
        "vsub.f32 s2, s2, s18\n\t"
        "vadd.f32 s2, s2, %[g]\n\t"
        "vmul.f32 s2, s2, %[h]\n\t"
        "vsub.f32 s3, s3, %[ri]\n\t"
        "vsub.f32 s3, s3, s19\n\t"
        "vadd.f32 s3, s3, %[g]\n\t"
        "vmul.f32 s3, s3, %[h]\n\t"
        "vsub.f32 s4, s4, %[ri]\n\t"
        "vsub.f32 s4, s4, s20\n\t"
        "vadd.f32 s4, s4, %[g]\n\t"
        "vmul.f32 s4, s4, %[h]\n\t"
        "vsub.f32 s5, s5, %[ri]\n\t"
        "vsub.f32 s5, s5, s21\n\t"
        "vadd.f32 s5, s5, %[g]\n\t"
        "vmul.f32 s5, s5, %[h]\n\t"
        "vsub.f32 s6, s6, %[ri]\n\t"
        "vsub.f32 s6, s6, s22\n\t"
        "vadd.f32 s6, s6, %[g]\n\t"
        "vmul.f32 s6, s6, %[h]\n\t"
        "vsub.f32 s7, s7, %[ri]\n\t"
        "vsub.f32 s7, s7, s23\n\t"
        "vadd.f32 s7, s7, %[g]\n\t"
        "vmul.f32 s7, s7, %[h]\n\t"
        "vsub.f32 s8, s8, %[ri]\n\t"
        "vsub.f32 s8, s8, s24\n\t"
        "vadd.f32 s8, s8, %[g]\n\t"
        "vmul.f32 s8, s8, %[h]\n\t"
        "vsub.f32 s9, s9, %[ri]\n\t"
        "vsub.f32 s9, s9, s25\n\t"
        "vadd.f32 s9, s9, %[g]\n\t"
        "vmul.f32 s9, s9, %[h]\n\t"
        "vsub.f32 s10, s10, %[ri]\n\t"
        "vsub.f32 s10, s10, s26\n\t"
        "vadd.f32 s10, s10, %[g]\n\t"
        "vmul.f32 s10, s10, %[h]\n\t"
        "vsub.f32 s11, s11, %[ri]\n\t"
        "vsub.f32 s11, s11, s27\n\t"
        "vadd.f32 s11, s11, %[g]\n\t"
        "vmul.f32 s11, s11, %[h]\n\t"
        "vstmia %[b], {s0-s11}\n\t"
      :
      : [b] "r"(b), [m] "r"(mean), [ri] "t"(mean_i), [g] "t"(grand), [h] "t"(half)
      : "s0", "s1", "s2", "s3", "s4", "s5", "s6", "s7", "s8", "s9", "s10", "s11", "s16", "s17",
        "s18", "s19", "s20", "s21", "s22", "s23", "s24", "s25", "s26", "s27", "memory");
}
#endif

#if defined(__x86_64__)
// y = B v from B's columns, 8 rows per vector: y[i..i+8) += column_j[i..i+8) * v[j] for
// j = 0 .. n - 1, a rounded product then a rounded sum (no fused multiply-add), so every
// y[i] is the same float as multiply()'s. Up to 64 rows (8 vectors) held in registers.
__attribute__((target("avx2"))) void multiply_columns_avx2(const float* columns,
                                                          std::size_t stride,
                                                          const float* v, std::size_t n,
                                                          float* y) {
  for (std::size_t i = 0; i < n; i += 64) {
    const std::size_t blocks = (n - i + 7) / 8 < 8 ? (n - i + 7) / 8 : 8;
    __m256 acc[8];
    for (auto& a : acc) a = _mm256_setzero_ps();
    const float* column = columns + i;
    for (std::size_t j = 0; j < n; ++j, column += stride) {
      const __m256 x = _mm256_set1_ps(v[j]);
#pragma GCC unroll 8
      for (std::size_t b = 0; b < 8; ++b) {
        if (b < blocks) {
          acc[b] = _mm256_add_ps(acc[b], _mm256_mul_ps(_mm256_loadu_ps(column + 8 * b), x));
        }
      }
    }
    alignas(32) float out[64];
    for (std::size_t b = 0; b < blocks; ++b) _mm256_store_ps(out + 8 * b, acc[b]);
    const std::size_t rows = n - i < 64 ? n - i : 64;
    for (std::size_t r = 0; r < rows; ++r) y[i + r] = out[r];
  }
}
#endif

}  // namespace

void PowerIterationMds::copy_columns() {
  const std::size_t stride = column_stride(n_);
  if (!kColumnCopy || !use_columns_) return;
  // In 8 x 8 tiles, so that both sides stay in a few cache lines; rows past n are 0.
  for (std::size_t jb = 0; jb < n_; jb += 8) {
    const std::size_t j_end = jb + 8 < n_ ? jb + 8 : n_;
    for (std::size_t ib = 0; ib < stride; ib += 8) {
      for (std::size_t j = jb; j < j_end; ++j) {
        float* column = columns_.data() + j * stride;
        for (std::size_t i = ib; i < ib + 8; ++i) {
          column[i] = i < n_ ? b_[i * n_ + j] : 0.0f;
        }
      }
    }
  }
}

void PowerIterationMds::product(const float* v, float* y) const {
#if defined(__x86_64__)
  if (kColumnCopy && use_columns_) {
    multiply_columns_avx2(columns_.data(), column_stride(n_), v, n_, y);
    return;
  }
#endif
  multiply(b_.data(), v, n_, y);
}

bool PowerIterationMds::init(std::size_t sensors, std::size_t dims, Arena& arena) {
  b_ = arena.take<float>(sensors * sensors);
  columns_ = arena.take<float>(sensors * column_stride(sensors));
  vectors_ = arena.take<float>(sensors * kMaxDims);
  positions_ = arena.take<float>(sensors * kMaxDims);
  work_ = arena.take<float>(sensors);
  previous_ = arena.take<float>(sensors);
  if (arena.failed()) {
    return false;
  }
  n_ = sensors;
  dims_ = dims;
  has_solution_ = false;
#if defined(__x86_64__)
  use_columns_ = !columns_.empty() && detail::detected_isa() >= detail::Isa::avx2;
#else
  use_columns_ = false;
#endif
  return true;
}

void PowerIterationMds::double_centre(std::span<const float> distances) {
  // Over the included sensors only: excluded rows and columns of B are 0, so their
  // components of every eigenvector stay 0 and they do not move the others' centre.
  // (The common case, everyone included, skips the per-element tests.)
  const std::uint64_t all = n_ >= 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << n_) - 1U;
  const bool everyone = (included_ & all) == all;
  std::size_t count = n_;
  if (!everyone) {
    count = 0;
    for (std::size_t i = 0; i < n_; ++i) count += included(i) ? 1U : 0U;
  }
  const float inv_n = count != 0 ? 1.0f / static_cast<float>(count) : 0.0f;
  float* row_mean = work_.data();
  float grand = 0.0f;
  for (std::size_t i = 0; i < n_; ++i) {
    float s = 0.0f;
    if (everyone) {
#if defined(__ARM_FP) && !defined(__aarch64__)
      if (n_ == 12) {
        s = squares12(distances.data() + i * n_, b_.data() + i * n_);
      } else
#endif
      {
        for (std::size_t j = 0; j < n_; ++j) {
          const float d = distances[i * n_ + j];
          b_[i * n_ + j] = d * d;
          s += d * d;
        }
      }
      row_mean[i] = s * inv_n;
    } else {
      for (std::size_t j = 0; j < n_; ++j) {
        const float d = included(j) ? distances[i * n_ + j] : 0.0f;
        b_[i * n_ + j] = d * d;
        s += d * d;
      }
      row_mean[i] = included(i) ? s * inv_n : 0.0f;
    }
    grand += row_mean[i];
  }
  grand *= inv_n;
  if (everyone) {
#if defined(__ARM_FP) && !defined(__aarch64__)
    if (n_ == 12) {
      for (std::size_t i = 0; i < n_; ++i) {
        centre_row12(b_.data() + i * n_, row_mean, row_mean[i], grand);
      }
      return;
    }
#endif
    for (std::size_t i = 0; i < n_; ++i) {
      for (std::size_t j = 0; j < n_; ++j) {
        b_[i * n_ + j] = -0.5f * (((b_[i * n_ + j] - row_mean[i]) - row_mean[j]) + grand);
      }
    }
    return;
  }
  for (std::size_t i = 0; i < n_; ++i) {
    for (std::size_t j = 0; j < n_; ++j) {
      b_[i * n_ + j] = included(i) && included(j)
                           ? -0.5f * (((b_[i * n_ + j] - row_mean[i]) - row_mean[j]) + grand)
                           : 0.0f;
    }
  }
}

std::size_t PowerIterationMds::iterate(std::size_t k, std::size_t max_iterations,
                                       float tolerance) {
  float* v = vectors_.data() + k * n_;
  float* y = work_.data();
  const std::uint64_t all = n_ >= 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << n_) - 1U;
  const bool everyone = (included_ & all) == all;
  const auto project_out_found = [&](float* x) {
    for (std::size_t m = 0; m < k; ++m) {
      const float* u = vectors_.data() + m * n_;
      subtract_scaled(x, u, dot(u, x, n_), n_);
    }
  };
  const auto normalise = [&](float* x) {
    const float norm = std::sqrt(dot(x, x, n_));
    if (!(norm > 0.0f)) {
      return false;
    }
    const float inv = 1.0f / norm;
    scale(x, inv, n_);
    return true;
  };

  // Deterministic start, not orthogonal to low-order structure in practice.
  const auto cold_start = [&]() {
    for (std::size_t i = 0; i < n_; ++i) {
      v[i] = included(i) ? static_cast<float>((i * (2 * k + 3) + k) % 7) - 3.0f +
                               0.25f * static_cast<float>(i)
                         : 0.0f;
    }
    project_out_found(v);
    if (!normalise(v)) {
      for (std::size_t i = 0; i < n_; ++i) {
        v[i] = (i == k && included(i)) ? 1.0f : 0.0f;
      }
      project_out_found(v);
      normalise(v);
    }
  };
  if (!has_solution_) {
    cold_start();
  } else {
    project_out_found(v);
    if (!normalise(v)) {
      cold_start();
    }
  }
  copy_vector(previous_.data(), v, n_);

  std::size_t used = 0;
  float shift = 0.0f;
  float lambda = 0.0f;
  for (int pass = 0; pass < 2; ++pass) {
    for (std::size_t it = 0; it < max_iterations; ++it) {
      product(v, y);
      // With everyone included and no shift this would add +-0 to each y[i], which leaves
      // it as it is (multiply() sums from +0, so no y[i] is -0): skipped.
      if (!everyone || shift != 0.0f) {
        for (std::size_t i = 0; i < n_; ++i) {
          y[i] = included(i) ? y[i] + shift * v[i] : 0.0f;
        }
      }
      project_out_found(y);
      if (!normalise(y)) {
        break;
      }
      ++used;
      if (tolerance > 0.0f) {
        float moved = 0.0f;
        for (std::size_t i = 0; i < n_; ++i) {
          const float d = std::fabs(y[i] - v[i]);
          moved = d > moved ? d : moved;
          v[i] = y[i];
        }
        if (moved < tolerance) {
          break;
        }
      } else {  // a fixed number of iterations (update_vector): no convergence test
        copy_vector(v, y, n_);
      }
    }
    product(v, y);
    lambda = dot(v, y, n_);
    if (lambda >= 0.0f || shift != 0.0f) {
      break;
    }
    // Settled on a negative eigenvalue: B + sigma I ranks eigenvalues algebraically.
    // Restart cold, since the current vector is the one the shift annihilates.
    shift = -lambda;
    cold_start();
  }
  eigenvalues_[k] = lambda;

  // Keep the orientation of the previous solution; a first solution gets its
  // largest-magnitude component positive.
  float orient = 0.0f;
  if (has_solution_) {
    orient = dot(v, previous_.data(), n_);
  } else {
    float biggest = 0.0f;
    for (std::size_t i = 0; i < n_; ++i) {
      if (std::fabs(v[i]) > std::fabs(biggest)) {
        biggest = v[i];
      }
    }
    orient = biggest;
  }
  if (orient < 0.0f) {
    for (std::size_t i = 0; i < n_; ++i) {
      v[i] = -v[i];
    }
  }
  return used;
}

void PowerIterationMds::finish() {
  for (std::size_t k = 0; k < dims_; ++k) {
    const float scale = eigenvalues_[k] > 0.0f ? std::sqrt(eigenvalues_[k]) : 0.0f;
    const float* v = vectors_.data() + k * n_;
    for (std::size_t i = 0; i < n_; ++i) {
      positions_[i * dims_ + k] = v[i] * scale;
    }
  }
  published_included_ = included_;
  has_solution_ = true;
}

void PowerIterationMds::update(std::span<const float> distances, std::size_t iterations) {
  double_centre(distances);
  copy_columns();
  for (std::size_t k = 0; k < dims_; ++k) {
    iterate(k, iterations, 0.0f);
  }
  finish();
}

std::size_t PowerIterationMds::solve(std::span<const float> distances,
                                     std::size_t max_iterations, float tolerance) {
  double_centre(distances);
  copy_columns();
  return iterate_all(max_iterations, tolerance);
}

std::size_t PowerIterationMds::solve_symmetric(std::span<const float> matrix,
                                               std::size_t max_iterations, float tolerance) {
  for (std::size_t k = 0; k < n_ * n_; ++k) {
    b_[k] = matrix[k];
  }
  copy_columns();
  return iterate_all(max_iterations, tolerance);
}

std::size_t PowerIterationMds::iterate_all(std::size_t max_iterations, float tolerance) {
  std::size_t most = 0;
  for (std::size_t k = 0; k < dims_; ++k) {
    const std::size_t used = iterate(k, max_iterations, tolerance);
    most = used > most ? used : most;
  }
  finish();
  return most;
}

}  // namespace bodyschema::dsp
