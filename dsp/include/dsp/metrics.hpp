// Layout metrics: how far an estimated sensor layout is from the true one, up to the
// freedoms MDS leaves open (translation, rotation, scale and, for some, reflection).
//
// For evaluation — tests, the host simulator, reports — not for the MCU hot path: it works
// in double precision. Pure, reentrant, no global state, never allocates (Eigen with fixed
// maximum sizes; built with EIGEN_NO_MALLOC). Stack: about 2 layouts x 64 x 3 doubles
// (3 KiB) plus a few 3x3 matrices.
//
// Layouts are row-major float arrays of n sensors x dims coordinates (dims 2 or 3,
// 2 <= n <= kMaxSensors); only the first n * dims values of each span are read.
// Every function returns a value >= 0, or kInvalidLayout (-1.0) when the input is
// degenerate: n < 2 or n > kMaxSensors, dims not 2 or 3, a span shorter than n * dims,
// a non-finite coordinate, or a layout too small to normalise (see each function).
#pragma once

#include <cstddef>
#include <span>

namespace bodyschema::dsp::metrics {

/// Returned for degenerate input; never a valid error (valid errors are >= 0).
inline constexpr double kInvalidLayout = -1.0;

/// Relative error e_r, eq. 11 of the paper (section 3.2):
///
///   e_r = (1/n) sum_i || G(-arg x_1) x_i / ||x_1||  -  G(-arg x^_1) x^_i / ||x^_1|| ||
///
/// with x = truth, x^ = estimate, and sensor index 0 playing the paper's x_1. Both layouts
/// are first taken about their own centroid (MDS output is centred; the paper's truth is
/// not), then each is divided by the norm of its sensor 0 and rotated so that sensor 0
/// lies on the +x axis. In 2D that rotation is G(-arg x_1). In 3D it is the minimal
/// rotation (about the axis x_1 x e_x, Rodrigues) taking x_1 to +x; a sensor 0 on -x is
/// turned by pi about z. Eq. 11 does not fix the roll about the x axis in 3D, so the 3D
/// value is not invariant under every rotation of the estimate: this literal metric is
/// 2D-first; procrustes_error() is the rotation-invariant one. A 3D layout with all
/// z = 0 gives exactly its 2D value.
///
/// Cost O(n x dims). kInvalidLayout also when sensor 0 sits (to within 1e-12 of the
/// layout's RMS radius) at the centroid of either layout.
double relative_error(std::span<const float> truth, std::span<const float> estimate,
                      std::size_t n, std::size_t dims);

/// relative_error() allowing the estimate to be mirrored first (2D: y -> -y, 3D:
/// z -> -z), whichever gives the smaller e_r: MDS fixes a layout only up to a reflection.
double relative_error_mirror(std::span<const float> truth, std::span<const float> estimate,
                             std::size_t n, std::size_t dims);

/// Procrustes error: both layouts centred, then the rotation or reflection Q and uniform
/// scale s that best map the estimate B onto the truth A (least squares; Q = U V^T from
/// the SVD U S V^T of B^T A, s = trace(S) / ||B||_F^2). Returns
///
///   RMS residual / RMS radius of the truth = ||A - s B Q||_F / ||A||_F,
///
/// 0 for a perfect estimate up to similarity, 1 for an estimate collapsed to a point
/// (best s = 0). Cost O(n x dims^2) plus a dims x dims SVD. kInvalidLayout also when the
/// truth is collapsed to a point.
double procrustes_error(std::span<const float> truth, std::span<const float> estimate,
                        std::size_t n, std::size_t dims);

/// The estimate mapped onto the truth by the same best rotation, reflection and scale
/// (and the truth's centroid), written to `aligned` (n x dims): for plotting estimated
/// over true positions. False (nothing written) for degenerate input.
bool procrustes_align(std::span<const float> truth, std::span<const float> estimate,
                      std::size_t n, std::size_t dims, std::span<float> aligned);

}  // namespace bodyschema::dsp::metrics
