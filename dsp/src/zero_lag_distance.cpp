#include "dsp/zero_lag_distance.hpp"

#include <cmath>

#include "dsp/similarity_distance.hpp"

namespace bodyschema::dsp {

static_assert(kMaxDims == 3, "the fixed-size initialisers below list three dimensions");
static_assert(ZeroLagDistance::kBasisColumns <= 8, "Jacobi on the Ritz matrix is sized for a few columns");

namespace {

// Eigen-decomposition of a symmetric k x k matrix (k <= N), cyclic Jacobi: `a` ends
// diagonal, `v` holds the eigenvectors as columns. Only square roots and the four
// operations: the same floats on every target.
template <std::size_t N>
void jacobi(float (&a)[N][N], float (&v)[N][N], std::size_t k) {
  for (std::size_t r = 0; r < N; ++r) {
    for (std::size_t c = 0; c < N; ++c) v[r][c] = r == c ? 1.0f : 0.0f;
  }
  for (int sweep = 0; sweep < 16; ++sweep) {
    float off = 0.0f;
    float diagonal = 0.0f;
    for (std::size_t p = 0; p < k; ++p) {
      diagonal += a[p][p] * a[p][p];
      for (std::size_t q = p + 1; q < k; ++q) off += a[p][q] * a[p][q];
    }
    // Diagonal to float precision (off-diagonal below 1e-7 of the norm), or NaN.
    if (!(off > 1e-14f * diagonal)) return;
    for (std::size_t p = 0; p < k; ++p) {
      for (std::size_t q = p + 1; q < k; ++q) {
        if (a[p][q] == 0.0f) continue;
        const float theta = (a[q][q] - a[p][p]) / (2.0f * a[p][q]);
        const float t = (theta >= 0.0f ? 1.0f : -1.0f) /
                        (std::fabs(theta) + std::sqrt(theta * theta + 1.0f));
        const float c = 1.0f / std::sqrt(t * t + 1.0f);
        const float s = t * c;
        for (std::size_t r = 0; r < k; ++r) {  // columns p and q
          const float arp = a[r][p];
          const float arq = a[r][q];
          a[r][p] = c * arp - s * arq;
          a[r][q] = s * arp + c * arq;
        }
        for (std::size_t r = 0; r < k; ++r) {  // rows p and q
          const float apr = a[p][r];
          const float aqr = a[q][r];
          a[p][r] = c * apr - s * aqr;
          a[q][r] = s * apr + c * aqr;
        }
        a[p][q] = 0.0f;
        a[q][p] = 0.0f;
        for (std::size_t r = 0; r < k; ++r) {
          const float vrp = v[r][p];
          const float vrq = v[r][q];
          v[r][p] = c * vrp - s * vrq;
          v[r][q] = s * vrp + c * vrq;
        }
      }
    }
  }
}

// A fixed, generic start vector entry in [-0.5, 0.5) (an integer hash: no libm, the
// same on every target).
float start_value(std::size_t row, std::size_t column) {
  std::uint32_t h = static_cast<std::uint32_t>(row + 1U) * 2654435761U ^
                    static_cast<std::uint32_t>(column + 1U) * 2246822519U;
  h ^= h >> 15;
  h *= 2246822519U;
  h ^= h >> 13;
  return static_cast<float>((h >> 8) & 0xFFFFU) / 65536.0f - 0.5f;
}

// Gram-Schmidt on the first k columns of y (column c at y + c * stride, m rows), in
// place; a column that vanishes (or is not finite) is replaced by a start vector first.
void orthonormalise(float* y, std::size_t stride, std::size_t m, std::size_t k) {
  for (std::size_t c = 0; c < k; ++c) {
    float* yc = y + c * stride;
    for (int attempt = 0; attempt < 2; ++attempt) {
      for (std::size_t p = 0; p < c; ++p) {
        const float* yp = y + p * stride;
        float dot = 0.0f;
        for (std::size_t r = 0; r < m; ++r) dot += yp[r] * yc[r];
        for (std::size_t r = 0; r < m; ++r) yc[r] -= dot * yp[r];
      }
      float norm = 0.0f;
      for (std::size_t r = 0; r < m; ++r) norm += yc[r] * yc[r];
      if (norm > 1e-30f && norm < 1e30f) {
        const float inv = 1.0f / std::sqrt(norm);
        for (std::size_t r = 0; r < m; ++r) yc[r] *= inv;
        break;
      }
      for (std::size_t r = 0; r < m; ++r) yc[r] = start_value(r, c);
    }
  }
}

}  // namespace

bool ZeroLagDistance::init(std::size_t sensors, std::size_t dims, Arena& arena) {
  if (sensors < 2 || sensors > kMaxSensors || dims < 1 || dims > kMaxDims) return false;
  cue_ = arena.take<float>(sensors * sensors);
  b_ = arena.take<float>(sensors * sensors);
  out_ = arena.take<float>(sensors * sensors);
  bases_ = arena.take<float>((kWeightSteps + 1) * sensors * kBasisColumns);
  product_ = arena.take<float>(sensors * kBasisColumns);
  map_first_ = arena.take<float>(sensors * kMaxDims);
  map_last_ = arena.take<float>(sensors * kMaxDims);
  means_ = arena.take<float>(sensors);
  index_ = arena.take<std::uint8_t>(sensors);
  if (arena.failed()) return false;
  n_ = sensors;
  dims_ = dims;
  m_ = 0;
  included_ = 0;
  bases_valid_ = false;
  weight_ = 0.0f;
  strain_first_ = strain_last_ = strain_chosen_ = consistency_ = 0.0f;
  return true;
}

void ZeroLagDistance::build_b(float w) {
  // B(w) = -1/2 J D(w)^2 J over the m sensors in the map, compact, from the upper
  // triangles (index_ increases, so a < b is i < j).
  const std::size_t n = n_;
  const std::size_t m = m_;
  const float keep = 1.0f - w;
  for (std::size_t a = 0; a < m; ++a) {
    b_[a * m + a] = 0.0f;
    for (std::size_t b = a + 1; b < m; ++b) {
      const std::size_t k = std::size_t{index_[a]} * n + index_[b];
      const float d = keep * distances_[k] + w * cue_[k];
      b_[a * m + b] = b_[b * m + a] = d * d;
    }
  }
  float grand = 0.0f;
  for (std::size_t a = 0; a < m; ++a) {
    float row = 0.0f;
    for (std::size_t b = 0; b < m; ++b) row += b_[a * m + b];
    means_[a] = row / static_cast<float>(m);
    grand += means_[a];
  }
  grand /= static_cast<float>(m);
  for (std::size_t a = 0; a < m; ++a) {
    for (std::size_t b = 0; b < m; ++b) {
      b_[a * m + b] = -0.5f * (b_[a * m + b] - means_[a] - means_[b] + grand);
    }
  }
}

float ZeroLagDistance::strain(std::size_t s, float w, bool keep_map) {
  // Also leaves candidate s's Ritz vectors in its basis (the next round's start) and,
  // for w = 0 and 1, the classical map in map_first_ / map_last_.
  const std::size_t m = m_;
  const std::size_t k = dims_;
  // k + kGuardColumns columns: subspace iteration finds the eigenvalues largest in
  // magnitude, and B of noisy distances is indefinite, so a negative eigenvalue larger
  // than the k-th positive one can take a column; the guards leave room for two.
  const std::size_t p = k + kGuardColumns;  // <= m: begin() asks for dims + 2 sensors
  build_b(w);
  float total = 0.0f;
  for (std::size_t e = 0; e < m * m; ++e) total += b_[e] * b_[e];
  // Bases and products are column-major (column c of m rows at c * n): B q is then a
  // sum of columns of B (B is symmetric), each y[r] summed over j in increasing order.
  const std::size_t stride = n_;
  float* q = bases_.data() + s * n_ * kBasisColumns;
  float* y = product_.data();
  const bool cold = !bases_valid_;
  if (cold) {
    for (std::size_t c = 0; c < p; ++c) {
      for (std::size_t r = 0; r < m; ++r) q[c * stride + r] = start_value(r, c);
    }
    orthonormalise(q, stride, m, p);
  }
  const auto multiply = [&]() {  // y = B q
    // Each y[r] is 0 plus B[j][r] q[j] for j = 0, 1, ... in that order; 8 rows at a time
    // in locals (registers: the compiler kept y in memory, a store-to-load chain per j),
    // the remaining rows one by one.
    for (std::size_t c = 0; c < p; ++c) {
      float* yc = y + c * stride;
      const float* qc = q + c * stride;
      std::size_t r0 = 0;
      for (; r0 + 8 <= m; r0 += 8) {
        float acc[8] = {0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f};
        for (std::size_t j = 0; j < m; ++j) {
          const float qj = qc[j];
          const float* bj = b_.data() + j * m + r0;  // row j = column j
          for (std::size_t e = 0; e < 8; ++e) acc[e] += bj[e] * qj;
        }
        for (std::size_t e = 0; e < 8; ++e) yc[r0 + e] = acc[e];
      }
      for (; r0 < m; ++r0) {
        float acc = 0.0f;
        for (std::size_t j = 0; j < m; ++j) acc += b_[j * m + r0] * qc[j];
        yc[r0] = acc;
      }
    }
  };
  const std::size_t iterations = cold ? kColdIterations : kWarmIterations;
  for (std::size_t it = 0; it < iterations; ++it) {
    multiply();
    orthonormalise(y, stride, m, p);
    for (std::size_t c = 0; c < p; ++c) {
      for (std::size_t r = 0; r < m; ++r) q[c * stride + r] = y[c * stride + r];
    }
  }
  // Rayleigh-Ritz: T = q' B q, its eigenpairs; the Ritz vectors become the next basis.
  multiply();
  float t[kBasisColumns][kBasisColumns] = {};
  float v[kBasisColumns][kBasisColumns] = {};
  for (std::size_t a = 0; a < p; ++a) {
    for (std::size_t c = 0; c < p; ++c) {
      float dot = 0.0f;
      for (std::size_t r = 0; r < m; ++r) dot += q[a * stride + r] * y[c * stride + r];
      t[a][c] = dot;
    }
  }
  for (std::size_t a = 0; a < p; ++a) {
    for (std::size_t c = a + 1; c < p; ++c) t[a][c] = t[c][a] = 0.5f * (t[a][c] + t[c][a]);
  }
  jacobi(t, v, p);
  std::size_t order[kBasisColumns] = {};
  for (std::size_t a = 0; a < p; ++a) order[a] = a;
  for (std::size_t a = 0; a < p; ++a) {  // Ritz values descending (selection sort)
    for (std::size_t c = a + 1; c < p; ++c) {
      if (t[order[c]][order[c]] > t[order[a]][order[a]]) {
        const std::size_t x = order[a];
        order[a] = order[c];
        order[c] = x;
      }
    }
  }
  for (std::size_t r = 0; r < m; ++r) {
    float u[kBasisColumns] = {};
    for (std::size_t c = 0; c < p; ++c) {
      for (std::size_t a = 0; a < p; ++a) u[c] += q[a * stride + r] * v[a][order[c]];
    }
    for (std::size_t c = 0; c < p; ++c) y[c * stride + r] = u[c];
  }
  for (std::size_t c = 0; c < p; ++c) {
    for (std::size_t r = 0; r < m; ++r) q[c * stride + r] = y[c * stride + r];
  }
  float top = 0.0f;
  // The classical maps of w = 0 and 1, row-major with stride kMaxDims (procrustes()).
  float* map = keep_map ? (s == 0 ? map_first_.data() : map_last_.data()) : nullptr;
  for (std::size_t c = 0; c < k; ++c) {
    const float lambda = t[order[c]][order[c]];
    const float positive = lambda > 0.0f ? lambda : 0.0f;
    top += positive * positive;
    if (map != nullptr) {
      const float scale = std::sqrt(positive);
      for (std::size_t r = 0; r < m; ++r) map[r * kMaxDims + c] = scale * q[c * stride + r];
    }
  }
  if (!(total > 0.0f)) return 1.0f;
  const float rho = 1.0f - top / total;
  return rho < 0.0f ? 0.0f : (rho > 1.0f ? 1.0f : rho);
}

float ZeroLagDistance::procrustes(const float* a, const float* b, std::size_t m, std::size_t k) {
  if (m < 2 || k < 1 || k > kMaxDims) return 1.0f;
  float mean_a[kMaxDims] = {0.0f, 0.0f, 0.0f};
  float mean_b[kMaxDims] = {0.0f, 0.0f, 0.0f};
  for (std::size_t r = 0; r < m; ++r) {
    for (std::size_t c = 0; c < k; ++c) {
      mean_a[c] += a[r * kMaxDims + c];
      mean_b[c] += b[r * kMaxDims + c];
    }
  }
  for (std::size_t c = 0; c < k; ++c) {
    mean_a[c] /= static_cast<float>(m);
    mean_b[c] /= static_cast<float>(m);
  }
  // M = B' A (k x k) of the centred maps, and the two squared norms.
  float cross[kMaxDims][kMaxDims] = {};
  float norm_a = 0.0f;
  float norm_b = 0.0f;
  for (std::size_t r = 0; r < m; ++r) {
    for (std::size_t p = 0; p < k; ++p) {
      const float bp = b[r * kMaxDims + p] - mean_b[p];
      const float ap = a[r * kMaxDims + p] - mean_a[p];
      norm_a += ap * ap;
      norm_b += bp * bp;
      for (std::size_t c = 0; c < k; ++c) cross[p][c] += bp * (a[r * kMaxDims + c] - mean_a[c]);
    }
  }
  if (!(norm_a > 0.0f) || !(norm_b > 0.0f)) return 1.0f;
  // The best rotation or reflection leaves ||A||^2 - (sum of the singular values of M)^2
  // / ||B||^2 at the best scale; the singular values are the square roots of the
  // eigenvalues of M'M.
  float gram[kMaxDims][kMaxDims] = {};
  for (std::size_t p = 0; p < k; ++p) {
    for (std::size_t c = 0; c < k; ++c) {
      float dot = 0.0f;
      for (std::size_t r = 0; r < k; ++r) dot += cross[r][p] * cross[r][c];
      gram[p][c] = dot;
    }
  }
  float vectors[kMaxDims][kMaxDims] = {};
  jacobi(gram, vectors, k);
  float nuclear = 0.0f;
  for (std::size_t c = 0; c < k; ++c) nuclear += gram[c][c] > 0.0f ? std::sqrt(gram[c][c]) : 0.0f;
  const float residual = norm_a - nuclear * nuclear / norm_b;
  return residual > 0.0f ? std::sqrt(residual / norm_a) : 0.0f;
}

bool ZeroLagDistance::begin(std::span<const float> distances, std::uint64_t included,
                            bool bounds_possible) {
  weight_ = 0.0f;
  strain_first_ = strain_last_ = strain_chosen_ = consistency_ = 0.0f;
  const std::size_t n = n_;
  if (bounds_possible || distances.size() < n * n) return false;
  std::size_t m = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (((included >> i) & 1U) != 0U) index_[m++] = static_cast<std::uint8_t>(i);
  }
  m_ = m;
  if (included_ != included) bases_valid_ = false;  // other sensors: their rows do not apply
  included_ = included;
  return m >= dims_ + 2;
}

template <typename Visit>
void ZeroLagDistance::each_pair(const Visit& visit) const {
  for (std::size_t a = 0; a < m_; ++a) {
    for (std::size_t b = a + 1; b < m_; ++b) visit(std::size_t{index_[a]}, std::size_t{index_[b]});
  }
}

template <typename ZeroLag>
void ZeroLagDistance::load_cue(const ZeroLag& zero_lag) {
  each_pair([&](std::size_t i, std::size_t j) { cue_[i * n_ + j] = zero_lag(i, j); });
}

std::span<const float> ZeroLagDistance::select(std::span<const float> distances,
                                               const SmoothedCorrelation& curves,
                                               std::uint64_t included, bool bounds_possible) {
  if (!begin(distances, included, bounds_possible)) return distances;
  load_cue([&](std::size_t i, std::size_t j) { return curves.zero_lag(i, j); });
  return choose(distances);
}

std::span<const float> ZeroLagDistance::select(std::span<const float> distances,
                                               std::span<const float> zero_lag,
                                               std::uint64_t included, bool bounds_possible) {
  if (zero_lag.size() < n_ * n_ || !begin(distances, included, bounds_possible)) return distances;
  load_cue([&](std::size_t i, std::size_t j) { return zero_lag[i * n_ + j]; });
  return choose(distances);
}

std::span<const float> ZeroLagDistance::choose(std::span<const float> distances) {
  const std::size_t n = n_;
  const std::size_t m = m_;
  // Step 1: g = sqrt(1 - S0) in place of S0 (upper triangle), and the calibration of the
  // distances on it.
  float sum_f = 0.0f;
  float sum_g = 0.0f;
  bool usable = true;
  each_pair([&](std::size_t i, std::size_t j) {
    const float f = distances[i * n + j];
    const float s0 = cue_[i * n + j];
    if (!(f > 0.0f) || !(f < 1e30f) || !(s0 == s0)) usable = false;  // no evidence, NaN
    const float g = SimilarityDistance::correlation_distance(s0);
    cue_[i * n + j] = g;
    sum_f += f;
    sum_g += g;
  });
  if (!usable) return distances;
  const float count = static_cast<float>(m * (m - 1) / 2);
  const float mean_f = sum_f / count;
  const float mean_g = sum_g / count;
  float fg = 0.0f;
  float gg = 0.0f;
  each_pair([&](std::size_t i, std::size_t j) {
    const float dg = cue_[i * n + j] - mean_g;
    fg += (distances[i * n + j] - mean_f) * dg;
    gg += dg * dg;
  });
  if (!(gg > 0.0f)) return distances;
  const float beta = fg / gg;
  if (!(beta > 0.0f)) return distances;
  const float alpha = mean_f - beta * mean_g;
  for (std::size_t a = 0; a < m; ++a) cue_[std::size_t{index_[a]} * (n + 1)] = 0.0f;
  each_pair([&](std::size_t i, std::size_t j) {
    const float v = alpha + beta * cue_[i * n + j];
    cue_[i * n + j] = v > 0.0f ? v : 0.0f;
    cue_[j * n + i] = cue_[i * n + j];
  });
  // Step 2: the strain share of every candidate weight.
  distances_ = distances;
  float best_rho = 2.0f;
  std::size_t best = 0;
  float rho_first = 1.0f;
  float rho_last = 1.0f;
  for (std::size_t s = 0; s <= kWeightSteps; ++s) {
    const float w = static_cast<float>(s) / static_cast<float>(kWeightSteps);
    const float rho = strain(s, w, s == 0 || s == kWeightSteps);
    if (s == 0) rho_first = rho;
    if (s == kWeightSteps) rho_last = rho;
    if (rho < best_rho) {
      best_rho = rho;
      best = s;
    }
  }
  bases_valid_ = true;
  strain_first_ = rho_first;
  strain_last_ = rho_last;
  strain_chosen_ = rho_first;  // of what is returned: the input until a blend is taken
  if (best == 0) return distances;
  // Step 3: the two cues' maps must agree within what neither holds. A heuristic bound,
  // not a test at a chosen level: sqrt(rho) is a relative residual of B, the Procrustes
  // error one of coordinates (B is quadratic in them: for small errors the first is
  // about twice the second; half the bound was measured, docs/DESIGN.md). At
  // rho(0) + rho(1) >= 1 it would pass any map (a Procrustes error never exceeds 1):
  // the distances are then too far from any map to judge, and the cue stays out.
  const float error = procrustes(map_first_.data(), map_last_.data(), m, dims_);
  const float bound = std::sqrt(rho_first + rho_last);
  consistency_ = bound > 0.0f ? error / bound : (error > 0.0f ? 1e30f : 0.0f);
  if (!(error <= bound) || !(bound < 1.0f)) return distances;
  const float w = static_cast<float>(best) / static_cast<float>(kWeightSteps);
  weight_ = w;
  strain_chosen_ = best_rho;
  for (std::size_t e = 0; e < n * n; ++e) out_[e] = distances[e];
  const float keep = 1.0f - w;
  each_pair([&](std::size_t i, std::size_t j) {
    const float v = keep * distances[i * n + j] + w * cue_[i * n + j];
    out_[i * n + j] = v;
    out_[j * n + i] = v;
  });
  return out_;
}

}  // namespace bodyschema::dsp
