// Motion beats by Short-Term PCA; see motion/motion_beats.h for the method and its departures.
#include "motion/motion_beats.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <span>
#include <string>

#include <Eigen/Eigenvalues>

#include "core/error.h"
#include "core/numerics.h"
#include "core/units.h"
#include "motion/joint_names.h"
#include "motion/rotation.h"

namespace cadence::motion {
namespace {

std::vector<double> energy_between_beats(const PointMatrix& points, double frame_time_s,
                                         const std::vector<int>& beat_frames);

using Eigen::MatrixXd;
using Eigen::VectorXd;

// Share of the clip's total variance the reduced basis keeps (the ST-PCA runs in that subspace).
constexpr double kKeptVariance = 0.999;
// Orthogonal-iteration steps per frame; warm-started from the previous frame's vectors.
constexpr int kTrackingIterations = 2;
// Detrending window for the curve's standard deviation (the hysteresis unit), in ST-PCA windows
// (so a slow drift does not raise the bar).
constexpr double kDetrendWindows = 8.0 / 3.0;
// Window used for a clip without movement (its curve has no beats anyway), seconds.
constexpr double kStillWindowS = 0.75;
// Automatic window (automatic_half_widths): velocities over the frames nearest this lag, seconds; the
// window's range, in beat periods at the ends of the tempo range; the span of the local statistics, in
// windows; the passes that localize it.
constexpr double kVelocityLagS = 1.0 / 30.0;
constexpr double kWindowRangeBeats = 2.0;
constexpr double kLocalSpanWindows = 2.0;
constexpr int kLocalWindowPasses = 2;
// Beat tracking (track_beats): cost per squared log deviation of an interval from k * TB, per grid
// point skipped, and of restarting the chain after a gap; the longest gap bridged, in TB; the closest
// two beats may be, in TB. A beat earns 1.
constexpr double kTrackTightness = 30.0;  // an interval 20 % off TB costs one beat
constexpr double kTrackSkipCost = 0.5;
constexpr double kTrackRestartCost = 1.5;
constexpr int kTrackMaxSkip = 3;
constexpr double kTrackMinSpacing = 0.6;
// Width of the interval histogram's Gaussian kernel, on log interval (about 5 %).
constexpr double kHistogramWidth = 0.05;
// Beats within this share of TB from the grid are inliers (the inner half of the nearest-point range).
constexpr double kGridTolerance = 0.25;
// AIST++ smooths the joint speed with sigma = 5 frames at 60 fps.
constexpr double kVelocitySmoothingS = 5.0 / 60.0;

struct Extremum {
  int frame = 0;
  double time_s = 0.0;  // sub-frame refined
  bool peak = false;
};

}  // namespace

void check_motion_beat_options(const MotionBeatOptions& o) {
  auto fail = [](const std::string& what) { throw ParameterError("motion beats: " + what); };
  if (!(o.window_s >= 0.0) || !std::isfinite(o.window_s))
    fail("window_s=" + std::to_string(o.window_s) + " must be >= 0 (0: automatic)");
  if (o.max_component < 1 || o.max_component > 6)
    fail("max_component=" + std::to_string(o.max_component) + " must be in [1, 6]");
  if (o.component < 0 || o.component > 6) fail("component=" + std::to_string(o.component) + " must be in [0, 6]");
  if (!(o.component_margin >= 0.0)) fail("component_margin=" + std::to_string(o.component_margin) + " must be >= 0");
  if (!(o.smoothing >= 0.0) || !std::isfinite(o.smoothing))
    fail("smoothing=" + std::to_string(o.smoothing) + " must be >= 0");
  if (!(o.hysteresis > 0.0) || !std::isfinite(o.hysteresis))
    fail("hysteresis=" + std::to_string(o.hysteresis) + " must be > 0");
  if (!(o.min_tempo_bpm > 0.0) || !(o.max_tempo_bpm > o.min_tempo_bpm) || !std::isfinite(o.max_tempo_bpm))
    fail("tempo range [" + std::to_string(o.min_tempo_bpm) + ", " + std::to_string(o.max_tempo_bpm) +
         "] must satisfy 0 < min < max");
  if (!(o.section_s >= 5.0) || !std::isfinite(o.section_s))
    fail("section_s=" + std::to_string(o.section_s) + " must be >= 5");
}

namespace {

// y minus its centred moving average (half width in frames, the window clamped at the ends).
VectorXd detrend(const VectorXd& y, int half) {
  const int n = static_cast<int>(y.size());
  std::vector<double> prefix(n + 1, 0.0);
  for (int t = 0; t < n; ++t) prefix[t + 1] = prefix[t] + y[t];
  VectorXd out(n);
  for (int t = 0; t < n; ++t) {
    const int lo = std::max(0, t - half), hi = std::min(n - 1, t + half);
    out[t] = y[t] - (prefix[hi + 1] - prefix[lo]) / (hi - lo + 1);
  }
  return out;
}

// Peaks and nadirs confirmed by a swing back of at least `delta` (a zigzag / hysteresis detector).
// Extrema on the first or last frame are clip boundaries, not beats.
std::vector<Extremum> find_extrema(const VectorXd& y, double delta, double frame_time_s) {
  std::vector<Extremum> out;
  const int n = static_cast<int>(y.size());
  if (n < 3 || !(delta > 0.0)) return out;
  auto emit = [&](int f, bool peak) {
    if (f <= 0 || f >= n - 1) return;
    const double offset = parabolic_peak_offset(y[f - 1], y[f], y[f + 1]);
    out.push_back({f, frames_to_seconds(f + offset, frame_time_s), peak});
  };
  int imax = 0, imin = 0, dir = 0;  // dir: +1 looking for a peak, -1 for a nadir, 0 not yet known
  for (int t = 1; t < n; ++t) {
    if (dir == 0) {
      if (y[t] > y[imax]) imax = t;
      if (y[t] < y[imin]) imin = t;
      if (y[t] <= y[imax] - delta) {
        emit(imax, true);
        dir = -1;
        imin = t;
      } else if (y[t] >= y[imin] + delta) {
        emit(imin, false);
        dir = +1;
        imax = t;
      }
    } else if (dir > 0) {
      if (y[t] > y[imax]) {
        imax = t;
      } else if (y[t] <= y[imax] - delta) {
        emit(imax, true);
        dir = -1;
        imin = t;
      }
    } else {
      if (y[t] < y[imin]) {
        imin = t;
      } else if (y[t] >= y[imin] + delta) {
        emit(imin, false);
        dir = +1;
        imax = t;
      }
    }
  }
  return out;
}

// Reduced coordinates one frame per column: rows 0..r-1 hold a frame's coordinates, rows r..ld-1 are
// zero, with ld (the column length) a multiple of kPacket. The per-frame kernels below then run over
// whole columns without remainders, and the zero rows stay zero through every update (0 * x = 0), so
// they change no sum.
constexpr int kPacket = 4;
int padded_length(int r) { return (r + kPacket - 1) / kPacket * kPacket; }

// kPacket doubles as one value (the GCC/Clang vector extension): two SSE2 operations in the default
// build, one AVX2 operation in stpca_curves' avx2 clone. Same operations in the same order either way,
// so both clones give the same bits. Passed by reference only (no ABI questions between clones).
typedef double Packet __attribute__((vector_size(kPacket * sizeof(double))));
[[gnu::always_inline]] inline void load(Packet& out, const double* p) { std::memcpy(&out, p, sizeof out); }
[[gnu::always_inline]] inline void store(double* p, const Packet& value) { std::memcpy(p, &value, sizeof value); }

// a . b over ld (a multiple of kPacket) values, kPacket partial sums.
[[gnu::always_inline]] inline double dot(const double* a, const double* b, int ld) {
  Packet acc = {0.0, 0.0, 0.0, 0.0}, x, y;
  for (int i = 0; i < ld; i += kPacket) {
    load(x, a + i);
    load(y, b + i);
    acc += x * y;
  }
  return (acc[0] + acc[1]) + (acc[2] + acc[3]);
}

// out = x * a + y * b elementwise over ld values (y may be null: out = x * a).
[[gnu::always_inline]] inline void scale_add(double* out, const double* x, double a, const double* y, double b, int ld) {
  Packet px, py;
  for (int i = 0; i < ld; i += kPacket) {
    load(px, x + i);
    Packet result = px * a;
    if (y) {
      load(py, y + i);
      result += py * b;
    }
    store(out + i, result);
  }
}

// Orthonormalizes the k columns of v (length ld each) in place (modified Gram-Schmidt); a column that
// vanishes is replaced by `fallback`'s column, re-orthogonalized.
[[gnu::always_inline]] inline void orthonormalize(double* v, const double* fallback, int k, int ld) {
  for (int j = 0; j < k; ++j) {
    double* vj = v + ld * j;
    for (int pass = 0; pass < 2; ++pass) {
      for (int i = 0; i < j; ++i) {
        const double* vi = v + ld * i;
        scale_add(vj, vj, 1.0, vi, -dot(vi, vj, ld), ld);
      }
      const double norm = std::sqrt(dot(vj, vj, ld));
      if (norm > 1e-300 && std::isfinite(norm)) {
        scale_add(vj, vj, 1.0 / norm, nullptr, 0.0, ld);
        break;
      }
      std::copy(fallback + ld * j, fallback + ld * (j + 1), vj);
    }
  }
}

// The window's second moment S2 (ld x r, column-major, both triangles) gains a a^T and/or loses b b^T
// (either may be null); the sum S1 likewise. One pass over S2 when a frame enters and one leaves.
[[gnu::always_inline]] inline void slide_window(double* s2, double* s1, int r, int ld, const double* a,
                                                const double* b) {
  Packet pa = {}, pb = {}, col;
  for (int j = 0; j < r; ++j) {
    double* column = s2 + ld * j;
    const double aj = a ? a[j] : 0.0, bj = b ? b[j] : 0.0;
    for (int i = 0; i < ld; i += kPacket) {
      load(col, column + i);
      if (a) load(pa, a + i);
      if (b) load(pb, b + i);
      if (a && b) {
        col = (col + pa * aj) - pb * bj;
      } else if (a) {
        col += pa * aj;
      } else {
        col -= pb * bj;
      }
      store(column + i, col);
    }
  }
  for (int i = 0; i < ld; ++i) s1[i] = a && b ? (s1[i] + a[i]) - b[i] : a ? s1[i] + a[i] : s1[i] - b[i];
}

// w = S2 v for K columns of v and w (length ld each), S2 symmetric (ld x r, column-major): w(:, j) is
// the sum over i of S2(:, i) v(i, j), summed in i order. B blocks of kPacket rows at a time with their
// B * K partial results held in registers: the B * K sums are independent, so the additions overlap
// instead of waiting on one another (each sum is still one chain in i order: the same bits).
template <int K, int B>
[[gnu::always_inline]] inline void symmetric_blocks(const double* s2, int r, int ld, const double* v, double* w, int e) {
  Packet acc[B][K], col;
  for (int b = 0; b < B; ++b)
    for (int j = 0; j < K; ++j) acc[b][j] = Packet{0.0, 0.0, 0.0, 0.0};
  for (int i = 0; i < r; ++i) {
    const double* column = s2 + static_cast<std::size_t>(ld) * i + e;
    double vi[K];
    for (int j = 0; j < K; ++j) vi[j] = v[ld * j + i];
    for (int b = 0; b < B; ++b) {
      load(col, column + kPacket * b);
      for (int j = 0; j < K; ++j) acc[b][j] += col * vi[j];
    }
  }
  for (int b = 0; b < B; ++b)
    for (int j = 0; j < K; ++j) store(w + ld * j + e + kPacket * b, acc[b][j]);
}

// The last `blocks` (< B) blocks of rows from row e.
template <int K, int B>
[[gnu::always_inline]] inline void symmetric_tail(const double* s2, int r, int ld, const double* v, double* w, int e,
                                                  int blocks) {
  if constexpr (B > 1) {
    if (blocks == B - 1) symmetric_blocks<K, B - 1>(s2, r, ld, v, w, e);
    else symmetric_tail<K, B - 1>(s2, r, ld, v, w, e, blocks);
  }
}

// About 12 accumulators: with the K broadcast values and one column they fill AVX2's 16 registers.
template <int K>
[[gnu::always_inline]] inline void symmetric_times(const double* s2, int r, int ld, const double* v, double* w) {
  constexpr int kBlocks = 12 / K;
  int e = 0;
  for (; e + kBlocks * kPacket <= ld; e += kBlocks * kPacket) symmetric_blocks<K, kBlocks>(s2, r, ld, v, w, e);
  symmetric_tail<K, kBlocks>(s2, r, ld, v, w, e, (ld - e) / kPacket);
}

// The connected ST-PCA curves of PC1..k (columns), on reduced coordinates zt (ld x frames, r of the
// ld rows used; see padded_length). kLd > 0: ld is the compile-time constant kLd (== zt.rows()), so the
// kernels' loops over ld are unrolled completely; 0: ld from zt. The operations and their order do not
// depend on kLd, so every instance gives the same bits.
template <int kLd>
[[gnu::always_inline]] inline MatrixXd stpca_curves_ld(const MatrixXd& zt, int r, int k, const std::vector<double>& halves) {
  const int n = static_cast<int>(zt.cols());
  const int ld = kLd > 0 ? kLd : static_cast<int>(zt.rows());
  const double* frames = zt.data();
  MatrixXd curves(n, k);  // row 0 is zero; the frame loop writes every later row
  curves.row(0).setZero();
  // Sum and sum of z z^T over the window (both triangles kept, so S2 v is a column sweep). Plain
  // loops over padded columns: at r <= ~30 the set-up cost of Eigen's blocked products dominates.
  std::vector<double> s2(static_cast<std::size_t>(ld) * r, 0.0), s1(ld, 0.0), mean(ld, 0.0);
  std::vector<double> v(static_cast<std::size_t>(ld) * k, 0.0), v_prev(v.size()), w(v.size()), step(ld, 0.0);
  double mean_dot[6];
  int lo = 0, hi = -1;
  for (int t = 0; t < n; ++t) {
    // The window is t +- half frames, half real: frames t +- floor(half) fully, the next two with the
    // weight of the fraction (so the window changes continuously with its length).
    const double half_frames = halves[static_cast<std::size_t>(t)];
    const int half = static_cast<int>(half_frames);
    const double edge = half_frames - half;
    const int new_lo = std::max(0, t - half), new_hi = std::min(n - 1, t + half);
    // Frames enter before they leave, one at a time (the sums then see the same operations in the
    // same order whatever the window does at the clip's ends).
    while (hi < new_hi || lo < new_lo) {
      const double* a = hi < new_hi ? frames + static_cast<std::size_t>(ld) * ++hi : nullptr;
      const bool fuse = a != nullptr && hi == new_hi && lo < new_lo && lo + 1 == new_lo;
      const double* b = (a == nullptr || fuse) && lo < new_lo ? frames + static_cast<std::size_t>(ld) * lo++ : nullptr;
      slide_window(s2.data(), s1.data(), r, ld, a, b);
    }
    const double* edge_lo = edge > 0.0 && lo > 0 && lo == t - half ? frames + static_cast<std::size_t>(ld) * (lo - 1) : nullptr;
    const double* edge_hi = edge > 0.0 && hi + 1 < n && hi == t + half ? frames + static_cast<std::size_t>(ld) * (hi + 1) : nullptr;
    const double count = hi - lo + 1 + (edge_lo ? edge : 0.0) + (edge_hi ? edge : 0.0);
    const double inverse_count = 1.0 / count;
    for (int i = 0; i < ld; ++i) mean[static_cast<std::size_t>(i)] = s1[static_cast<std::size_t>(i)];
    if (edge_lo) scale_add(mean.data(), mean.data(), 1.0, edge_lo, edge, ld);
    if (edge_hi) scale_add(mean.data(), mean.data(), 1.0, edge_hi, edge, ld);
    for (int i = 0; i < ld; ++i) mean[static_cast<std::size_t>(i)] *= inverse_count;
    if (t == 0) {
      const Eigen::Map<const MatrixXd, 0, Eigen::OuterStride<>> s2_map(s2.data(), r, r, Eigen::OuterStride<>(ld));
      const Eigen::Map<const VectorXd> mean_map(mean.data(), r);
      const MatrixXd cov = s2_map / count - mean_map * mean_map.transpose();
      Eigen::SelfAdjointEigenSolver<MatrixXd> es(cov);
      for (int j = 0; j < k; ++j)
        for (int i = 0; i < r; ++i) v[static_cast<std::size_t>(ld * j + i)] = es.eigenvectors()(i, r - 1 - j);
      v_prev = v;
      continue;
    }
    v_prev = v;
    for (int it = 0; it < kTrackingIterations; ++it) {
      // Window covariance times v without forming it: (S2 / count - mean mean^T) v, with S2 v as a
      // sweep over S2's columns (S2 is symmetric): w_j += S2(:, i) v(i, j).
      for (int j = 0; j < k; j += 3) {
        switch (std::min(3, k - j)) {
          case 1: symmetric_times<1>(s2.data(), r, ld, v.data() + ld * j, w.data() + ld * j); break;
          case 2: symmetric_times<2>(s2.data(), r, ld, v.data() + ld * j, w.data() + ld * j); break;
          default: symmetric_times<3>(s2.data(), r, ld, v.data() + ld * j, w.data() + ld * j); break;
        }
      }
      for (int j = 0; j < k; ++j) {
        double* wj = w.data() + ld * j;
        const double* vj = v.data() + ld * j;
        if (edge_lo) scale_add(wj, wj, 1.0, edge_lo, edge * dot(edge_lo, vj, ld), ld);
        if (edge_hi) scale_add(wj, wj, 1.0, edge_hi, edge * dot(edge_hi, vj, ld), ld);
      }
      for (int j = 0; j < k; ++j) mean_dot[j] = dot(mean.data(), v.data() + ld * j, ld);
      for (int j = 0; j < k; ++j)
        scale_add(v.data() + ld * j, w.data() + ld * j, inverse_count, mean.data(), -mean_dot[j], ld);
      orthonormalize(v.data(), v_prev.data(), k, ld);
    }
    const double* now = frames + static_cast<std::size_t>(ld) * t;
    scale_add(step.data(), now, 1.0, now - ld, -1.0, ld);
    for (int j = 0; j < k; ++j) {
      double* vj = v.data() + ld * j;
      const double* pj = v_prev.data() + ld * j;
      // The paper's reversal, eq. (3): keep each basis pointing the way it pointed a frame ago.
      if (dot(vj, pj, ld) < 0.0) scale_add(vj, vj, -1.0, nullptr, 0.0, ld);
      // step . (v + v_prev) / 2: the trapezoid rule along the path.
      curves(t, j) = curves(t - 1, j) + 0.5 * (dot(step.data(), vj, ld) + dot(step.data(), pj, ld));
    }
  }
  return curves;
}

// stpca_curves_ld with ld fixed for the padded lengths up to 32 (the reduced bases of human rigs at
// kKeptVariance), the general loop beyond. Cloned for AVX2, picked at load time on CPUs that have it.
__attribute__((target_clones("avx2", "default"))) MatrixXd stpca_curves(const MatrixXd& zt, int r, int k, const std::vector<double>& halves) {
  switch (zt.rows()) {
    case 4: return stpca_curves_ld<4>(zt, r, k, halves);
    case 8: return stpca_curves_ld<8>(zt, r, k, halves);
    case 12: return stpca_curves_ld<12>(zt, r, k, halves);
    case 16: return stpca_curves_ld<16>(zt, r, k, halves);
    case 20: return stpca_curves_ld<20>(zt, r, k, halves);
    case 24: return stpca_curves_ld<24>(zt, r, k, halves);
    case 28: return stpca_curves_ld<28>(zt, r, k, halves);
    case 32: return stpca_curves_ld<32>(zt, r, k, halves);
    default: return stpca_curves_ld<0>(zt, r, k, halves);
  }
}

// Rice's mean period of the mean-removed points z over frames [a, b]: T = 2 pi sigma_x / sigma_v,
// the variances summed over all coordinates, sigma_v from the displacement over `lag` frames (both
// about their means over the span). From prefix sums: p1/p2 of z and |z|^2, q1/q2 of the velocity
// u(t) = (z(t + lag) - z(t)) / (lag dt) and |u|^2 (m = n - lag velocities).
struct PeriodSums {
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  RowMajor p1, q1;  // row t: the sum over frames [0, t) (rows contiguous: period() reads two of them)
  VectorXd p2, q2;
  int m = 0;
  double period(int a, int b) const {
    const double count = b - a + 1;
    const double vx = (p2[b + 1] - p2[a]) / count - ((p1.row(b + 1) - p1.row(a)) / count).squaredNorm();
    const int va = std::min(a, m - 1), vb = std::min(b, m - 1);
    const double vcount = vb - va + 1;
    const double vv = (q2[vb + 1] - q2[va]) / vcount - ((q1.row(vb + 1) - q1.row(va)) / vcount).squaredNorm();
    return vx > 0.0 && vv > 0.0 ? 2.0 * std::numbers::pi * std::sqrt(vx / vv) : 0.0;
  }
};

// The automatic window, per frame: the local mean period of the motion. T = 2 pi sigma_x / sigma_v is
// Rice's mean period of a stationary signal (one cycle of a sinusoid); here over all coordinates of
// the mean-removed points z (frames x dims), the velocity from the displacement over the frames
// nearest kVelocityLagS (so 30, 60 and 120 fps takes of one motion are measured alike, and mocap
// jitter at 120 fps does not shorten the window). Local: T(t) over the frames t +- T (a span of
// kLocalSpanWindows windows), in two passes from the clip's T. A whole-clip T is dominated by the
// slowest changes of a long take, which a synthesized dance made of its pieces does not have; the
// local T describes each piece alike. T
// scales with the motion's speed, and so do the smoothing and the detrending (fractions of the
// window): the detector is speed-equivariant by construction. Clamped to two beat periods at the ends
// of the tempo range (0.4-4 s at 30-300 BPM): a slow, large sway of the whole body would otherwise set
// a window of many seconds, in which the faster beat of the legs is lost (test_motion_beats.cpp,
// component choice). Returns the half-widths in frames (real: the window's edge
// frames are weighted by the fraction), changing by at most one frame per frame, so the sliding
// window's ends never move backwards.
std::vector<double> automatic_half_widths(const Eigen::MatrixXf& z, double frame_time_s, const MotionBeatOptions& o) {
  const int n = static_cast<int>(z.rows());
  const int r = static_cast<int>(z.cols());
  const int lag = std::max(1, static_cast<int>(std::lround(kVelocityLagS / frame_time_s)));
  const double lo_window = kWindowRangeBeats * bpm_to_period_s(o.max_tempo_bpm);
  const double hi_window = kWindowRangeBeats * bpm_to_period_s(o.min_tempo_bpm);
  std::vector<double> window(static_cast<std::size_t>(n), kStillWindowS);
  if (n > lag + 1) {
    PeriodSums sums;
    sums.m = n - lag;
    // Row / element 0 is the empty sum; the loop below writes every later one.
    sums.p1.resize(n + 1, r);
    sums.p2.resize(n + 1);
    sums.q1.resize(sums.m + 1, r);
    sums.q2.resize(sums.m + 1);
    sums.p1.row(0).setZero();
    sums.q1.row(0).setZero();
    sums.p2[0] = sums.q2[0] = 0.0;
    const double lag_s = lag * frame_time_s;
    const PeriodSums::RowMajor zd = z.cast<double>();
    Eigen::RowVectorXd u(r);
    for (int t = 0; t < n; ++t) {
      sums.p1.row(t + 1) = sums.p1.row(t) + zd.row(t);
      sums.p2[t + 1] = sums.p2[t] + zd.row(t).squaredNorm();
      if (t < sums.m) {
        u = (zd.row(t + lag) - zd.row(t)) / lag_s;
        sums.q1.row(t + 1) = sums.q1.row(t) + u;
        sums.q2[t + 1] = sums.q2[t] + u.squaredNorm();
      }
    }
    const double clip_period = sums.period(0, n - 1);
    if (clip_period > 0.0) {
      std::fill(window.begin(), window.end(), std::clamp(clip_period, lo_window, hi_window));
      std::vector<double> next(window.size());
      // Two passes: the span from the clip's period, then from the first pass's local one. (Iterated
      // further, the map does not settle everywhere: some frames alternate between two values.)
      for (int pass = 0; pass < kLocalWindowPasses; ++pass) {
        for (int t = 0; t < n; ++t) {
          const double w = window[static_cast<std::size_t>(t)];
          const int h = std::max(lag, static_cast<int>(std::lround(seconds_to_frames(kLocalSpanWindows * w / 2.0, frame_time_s))));
          const double period = sums.period(std::max(0, t - h), std::min(n - 1, t + h));
          next[static_cast<std::size_t>(t)] = period > 0.0 ? std::clamp(period, lo_window, hi_window) : w;
        }
        window.swap(next);
      }
    }
  }
  std::vector<double> halves(static_cast<std::size_t>(n));
  for (int t = 0; t < n; ++t)
    halves[static_cast<std::size_t>(t)] =
        std::clamp(seconds_to_frames(window[static_cast<std::size_t>(t)] / 2.0, frame_time_s), 1.0, static_cast<double>(n));
  for (int t = 1; t < n; ++t)
    halves[static_cast<std::size_t>(t)] = std::min(halves[static_cast<std::size_t>(t)], halves[static_cast<std::size_t>(t - 1)] + 1.0);
  for (int t = n - 2; t >= 0; --t)
    halves[static_cast<std::size_t>(t)] = std::min(halves[static_cast<std::size_t>(t)], halves[static_cast<std::size_t>(t + 1)] + 1.0);
  return halves;
}

struct ComponentResult {
  VectorXd curve;
  std::vector<Extremum> extrema;  // coarse beats
  BeatGrid grid;
};

// smoothing_s: the Gaussian's sigma; detrend_s: the moving average removed before the curve's std.
ComponentResult analyse_curve(const VectorXd& raw_curve, double frame_time_s, double smoothing_s, double detrend_s,
                              const MotionBeatOptions& o, double scale, bool minima_only) {
  ComponentResult result;
  result.curve = raw_curve;
  const std::vector<double> smoothed = gaussian_smooth(std::span<const double>(raw_curve.data(), static_cast<std::size_t>(raw_curve.size())),
                                                       seconds_to_frames(smoothing_s, frame_time_s));
  const VectorXd smooth = Eigen::Map<const VectorXd>(smoothed.data(), raw_curve.size());
  const int half = std::max(1, static_cast<int>(std::lround(seconds_to_frames(detrend_s / 2.0, frame_time_s))));
  const VectorXd flat = detrend(smooth, half);
  const double sigma = std::sqrt(flat.squaredNorm() / static_cast<double>(flat.size()));
  // A still clip has a curve of rounding noise; it has no beats.
  if (!(sigma > 1e-9 * scale)) return result;
  std::vector<Extremum> extrema = find_extrema(smooth, o.hysteresis * sigma, frame_time_s);
  if (minima_only)
    extrema.erase(std::remove_if(extrema.begin(), extrema.end(), [](const Extremum& e) { return e.peak; }),
                  extrema.end());
  result.extrema = std::move(extrema);
  std::vector<double> times;
  for (const Extremum& e : result.extrema) times.push_back(e.time_s);
  result.grid = regularize_beats(times, !minima_only, o.min_tempo_bpm, o.max_tempo_bpm, 0.0,
                                 frames_to_seconds(static_cast<double>(raw_curve.size() - 1), frame_time_s));
  return result;
}

// Mean kinetic energy per unit mass of the points at each frame, (units/s)^2 / 2.
VectorXd kinetic_energy(const PointMatrix& points, double frame_time_s) {
  const int n = static_cast<int>(points.rows());
  const int count = static_cast<int>(points.cols() / 3);
  VectorXd energy = VectorXd::Zero(n);
  if (n < 2 || count == 0) return energy;
  for (int t = 0; t < n; ++t) {
    const int a = std::max(0, t - 1), b = std::min(n - 1, t + 1);
    const double dt = frames_to_seconds(b - a, frame_time_s);
    energy[t] = 0.5 * (points.row(b) - points.row(a)).squaredNorm() / (dt * dt) / count;
  }
  return energy;
}

// Mean joint speed per frame (the AIST++ kinetic velocity), units/s.
VectorXd mean_speed(const PointMatrix& points, double frame_time_s) {
  const int n = static_cast<int>(points.rows());
  const int count = static_cast<int>(points.cols() / 3);
  VectorXd speed = VectorXd::Zero(n);
  if (n < 2 || count == 0) return speed;
  for (int t = 0; t < n; ++t) {
    const int a = std::max(0, t - 1), b = std::min(n - 1, t + 1);
    const double dt = frames_to_seconds(b - a, frame_time_s);
    double sum = 0.0;
    for (int p = 0; p < count; ++p) sum += (points.block<1, 3>(b, 3 * p) - points.block<1, 3>(a, 3 * p)).norm();
    speed[t] = sum / count / dt;
  }
  return speed;
}

}  // namespace

const char* beat_method_name(BeatMethod method) {
  switch (method) {
    case BeatMethod::stpca: return "stpca";
    case BeatMethod::global_pca: return "global-pca";
    case BeatMethod::velocity: return "velocity";
  }
  return "stpca";
}

const char* beat_points_name(BeatPoints points) { return points == BeatPoints::roles ? "roles" : "joints"; }

bool parse_beat_points(const std::string& name, BeatPoints& out_points) {
  if (name == "joints") out_points = BeatPoints::joints;
  else if (name == "roles") out_points = BeatPoints::roles;
  else return false;
  return true;
}

bool parse_beat_method(const std::string& name, BeatMethod& out_method) {
  for (BeatMethod m : {BeatMethod::stpca, BeatMethod::global_pca, BeatMethod::velocity})
    if (name == beat_method_name(m)) {
      out_method = m;
      return true;
    }
  return false;
}

std::vector<int> track_beats(const std::vector<double>& t, const std::vector<double>& period_s) {
  const int n = static_cast<int>(t.size());
  if (period_s.size() != t.size())
    throw ParameterError("track_beats: " + std::to_string(period_s.size()) + " periods for " + std::to_string(n) +
                         " beats");
  std::vector<double> score(static_cast<std::size_t>(n), 0.0);
  std::vector<int> from(static_cast<std::size_t>(n), -1);
  // best_before[i]: the index of the best score among 0..i (for restarts).
  std::vector<int> best_before(static_cast<std::size_t>(n), -1);
  int restart_end = 0;  // beats [0, restart_end) are at least kTrackMinSpacing * TB before t[i]
  for (int i = 0; i < n; ++i) {
    const double tb = period_s[static_cast<std::size_t>(i)];
    double best = 1.0;  // a chain starting here
    int arg = -1;
    if (tb > 0.0) {
      while (restart_end < i && t[static_cast<std::size_t>(restart_end)] <= t[static_cast<std::size_t>(i)] - kTrackMinSpacing * tb)
        ++restart_end;
      if (restart_end > 0) {
        const int j = best_before[static_cast<std::size_t>(restart_end - 1)];
        const double s = score[static_cast<std::size_t>(j)] + 1.0 - kTrackRestartCost;
        if (s > best) best = s, arg = j;
      }
      for (int j = restart_end - 1; j >= 0; --j) {
        const double d = t[static_cast<std::size_t>(i)] - t[static_cast<std::size_t>(j)];
        if (d > (kTrackMaxSkip + 0.5) * tb) break;
        const double k = std::max(1.0, std::round(d / tb));
        const double deviation = std::log(d / (k * tb));
        const double cost = std::min(kTrackTightness * deviation * deviation + kTrackSkipCost * (k - 1.0), kTrackRestartCost);
        const double s = score[static_cast<std::size_t>(j)] + 1.0 - cost;
        if (s > best) best = s, arg = j;
      }
    }
    score[static_cast<std::size_t>(i)] = best;
    from[static_cast<std::size_t>(i)] = arg;
    const int prev = i > 0 ? best_before[static_cast<std::size_t>(i - 1)] : -1;
    best_before[static_cast<std::size_t>(i)] = prev >= 0 && score[static_cast<std::size_t>(prev)] >= best ? prev : i;
  }
  if (n == 0) return {};
  return backtrack(from, best_before[static_cast<std::size_t>(n - 1)]);
}

namespace {

// Kim et al.: the most frequent beat interval. A kernel density over the log intervals (between beats
// `lag` apart, divided by lag) in [min_period, max_period], evaluated at each interval; the mode is then
// refined by the mean of the intervals near it. 0 when no interval is in range.
double histogram_period_s(const std::vector<double>& t, int lag, double min_period, double max_period) {
  const int n = static_cast<int>(t.size());
  std::vector<double> log_intervals;
  for (int i = 0; i + lag < n; ++i) {
    const double d = (t[i + lag] - t[i]) / lag;
    if (d >= min_period && d <= max_period) log_intervals.push_back(std::log(d));
  }
  if (log_intervals.empty()) return 0.0;
  double best_density = -1.0, mode = log_intervals.front();
  for (double c : log_intervals) {
    double density = 0.0;
    for (double d : log_intervals) {
      const double u = (d - c) / kHistogramWidth;
      density += std::exp(-0.5 * u * u);
    }
    if (density > best_density) {
      best_density = density;
      mode = c;
    }
  }
  double sum = 0.0;
  int count = 0;
  for (double d : log_intervals)
    if (std::abs(d - mode) <= 2.0 * kHistogramWidth) {
      sum += std::exp(d);
      ++count;
    }
  return sum / count;
}

// Signed distance of `time` from the nearest point of the grid phase + k * period.
double grid_residual(double time, double phase, double period) {
  const double k = std::round((time - phase) / period);
  return time - phase - k * period;
}

// The grid's phase: the beat whose grid holds the most other beats (ties: the smallest total residual).
double grid_phase_s(const std::vector<double>& t, double period) {
  double phase = t.front(), best_score = -1.0;
  for (double candidate : t) {
    double score = 0.0;
    for (double time : t) {
      const double r = std::abs(grid_residual(time, candidate, period)) / (kGridTolerance * period);
      if (r <= 1.0) score += 2.0 - r;
    }
    if (score > best_score) {
      best_score = score;
      phase = candidate;
    }
  }
  return phase;
}

// Least-squares fit t = phase + k * TB on the inliers, a few rounds from (period, phase). The fit refines
// TB but may not leave the histogram's neighbourhood (that would be another tempo, which the histogram
// did not pick).
void fit_grid(const std::vector<double>& t, double histogram_period, double& period, double& phase) {
  const int n = static_cast<int>(t.size());
  for (int round = 0; round < 4; ++round) {
    double sk = 0, st = 0, skk = 0, skt = 0;
    int m = 0;
    const double origin = phase;
    for (int i = 0; i < n; ++i) {
      const double k = std::round((t[i] - origin) / period);
      const double r = t[i] - origin - k * period;
      if (std::abs(r) > kGridTolerance * period) continue;
      sk += k;
      st += t[i];
      skk += k * k;
      skt += k * t[i];
      ++m;
    }
    if (m < 1) break;
    const double denom = m * skk - sk * sk;
    if (m >= 2 && denom > 0.0) {
      const double fitted = (m * skt - sk * st) / denom;
      if (fitted > 0.8 * histogram_period && fitted < 1.25 * histogram_period) period = fitted;
      phase = (st - period * sk) / m;
    } else {
      phase = st / m - period * sk / m;
    }
  }
}

// Fills grid.inliers (within tolerance, at most one beat per grid point: the closest) and
// grid.confidence (F-measure of beats against grid points, times the timing factor; see the header).
void score_grid(const std::vector<double>& t, double span_begin_s, double span_end_s, BeatGrid& grid) {
  const int n = static_cast<int>(t.size());
  const double period = grid.period_s, phase = grid.phase_s;
  std::vector<double> rs(n);
  const double k0 = std::round((t.front() - phase) / period);
  const double k1 = std::round((t.back() - phase) / period);
  const int span = static_cast<int>(k1 - k0) + 1;
  std::vector<int> best_at(std::max(span, 1), -1);  // per grid index, offset by the first index
  for (int i = 0; i < n; ++i) {
    const double k = std::round((t[i] - phase) / period);
    rs[i] = t[i] - phase - k * period;
    const int slot = static_cast<int>(k - k0);
    if (std::abs(rs[i]) > kGridTolerance * period || slot < 0 || slot >= span) continue;
    if (best_at[slot] < 0 || std::abs(rs[i]) < std::abs(rs[best_at[slot]])) best_at[slot] = i;
  }
  double abs_residual = 0.0;
  for (int slot = 0; slot < span; ++slot)
    if (best_at[slot] >= 0) {
      grid.inliers.push_back(best_at[slot]);
      abs_residual += std::abs(rs[best_at[slot]]);
    }
  const int matched = static_cast<int>(grid.inliers.size());
  if (matched == 0) return;
  const double precision = static_cast<double>(matched) / n;
  // Recall over the whole span asked for (the clip), so a few regular beats in a long clip score low.
  int grid_points = span;
  if (span_end_s > span_begin_s) {
    const double first = std::ceil((span_begin_s - phase) / period), last = std::floor((span_end_s - phase) / period);
    grid_points = std::max(span, static_cast<int>(last - first) + 1);
  }
  const double recall = static_cast<double>(matched) / grid_points;
  const double f_measure = 2.0 * precision * recall / (precision + recall);
  const double timing = 1.0 - (abs_residual / matched) / (kGridTolerance * period);
  grid.confidence = std::clamp(f_measure * timing, 0.0, 1.0);
}

}  // namespace

BeatGrid regularize_beats(const std::vector<double>& t, bool alternating, double min_tempo_bpm,
                          double max_tempo_bpm, double span_begin_s, double span_end_s) {
  BeatGrid grid;
  const int n = static_cast<int>(t.size());
  if (n < 2) return grid;
  const int lag = (alternating && n >= 3) ? 2 : 1;
  const double histogram_period =
      histogram_period_s(t, lag, bpm_to_period_s(max_tempo_bpm), bpm_to_period_s(min_tempo_bpm));
  if (histogram_period == 0.0) return grid;
  double period = histogram_period;
  double phase = grid_phase_s(t, period);
  fit_grid(t, histogram_period, period, phase);
  grid.period_s = period;
  grid.phase_s = phase;
  score_grid(t, span_begin_s, span_end_s, grid);
  return grid;
}

namespace {

// The root's heading removed from root-relative points, in place: each frame turned about the world up
// axis by minus the heading of the root's rotation channels (a rest axis projected on the floor plane).
void remove_root_heading(const Motion& motion, int up, PointMatrix& points) {
  const int h1 = (up + 1) % 3, h2 = (up + 2) % 3;
  const EulerOrder order = joint_euler_order(motion.skeleton, 0);
  const std::array<int, 3> columns = rotation_columns(motion.skeleton, 0);
  const int count = static_cast<int>(points.cols() / 3);
  for (int f = 0; f < motion.frame_count(); ++f) {
    Eigen::Vector3d angles = Eigen::Vector3d::Zero();
    for (int a = 0; a < 3; ++a)
      if (columns[static_cast<std::size_t>(a)] >= 0) angles[a] = motion.channels(f, columns[static_cast<std::size_t>(a)]);
    const Eigen::Matrix3d r = euler_to_matrix(order, angles);
    // A rest axis that stays clear of the up axis: the one of h1/h2 the rotation keeps most horizontal.
    Eigen::Vector3d axis = r.col(h1);
    if (std::abs(axis[up]) > 0.9) axis = r.col(h2);
    const double heading = std::atan2(axis[h2], axis[h1]);
    const double c = std::cos(heading), s = std::sin(heading);
    for (int p = 0; p < count; ++p) {
      const double x = points(f, 3 * p + h1), y = points(f, 3 * p + h2);
      points(f, 3 * p + h1) = c * x + s * y;   // rotate by -heading about the up axis
      points(f, 3 * p + h2) = -s * x + c * y;
    }
  }
}

PointMatrix root_relative_joints(const Motion& motion) {
  FkOptions fk;
  fk.include_end_sites = false;  // the paper's joint positions; End Sites add no degree of freedom
  fk.relative_to_root = true;
  return forward_kinematics(motion, fk);
}

// Segment lengths of the canonical body, in body heights (Winter, "Biomechanics and Motor Control of
// Human Movement", Fig. 4.1, after Drillis & Contini): hip joint to shoulder 0.288, thigh 0.245, shank
// 0.246, upper arm 0.186, forearm 0.146; the hip joint centres about 0.1 apart and the shoulder joints
// about 0.2 (between the pelvis and the biacromial breadths, 0.191 and 0.259); shoulders to the head's
// joint about 0.1.
constexpr double kTorsoLength = 0.288;
constexpr double kHipHalfWidth = 0.05;
constexpr double kShoulderHalfWidth = 0.1;
constexpr double kThighLength = 0.245;
constexpr double kShankLength = 0.246;
constexpr double kUpperArmLength = 0.186;
constexpr double kForearmLength = 0.146;
constexpr double kNeckLength = 0.1;

// `v` normalized; `fallback` (the previous frame's direction) when it has no length.
Eigen::Vector3d unit_or(const Eigen::Vector3d& v, const Eigen::Vector3d& fallback) {
  const double n = v.norm();
  return n > 1e-12 ? Eigen::Vector3d(v / n) : fallback;
}

// `v` without its component along the unit vector `axis`, normalized (fallback as unit_or).
Eigen::Vector3d perpendicular_unit(const Eigen::Vector3d& v, const Eigen::Vector3d& axis, const Eigen::Vector3d& fallback) {
  return unit_or(v - v.dot(axis) * axis, fallback);
}

// A torso segment of role_beat_points between two role joints (pelvis -> spine, chest -> neck). Where
// `to` sits at `from`'s place (cgspeed's LowerBack at the Hips, Neck at Spine1) the segment has no
// direction of its own; as the retarget carries such a bone (motion/retarget.h, step 2), it takes the
// rest offset from `from` to the first joint on the way from `to` towards `toward` that lies elsewhere,
// turned by `from`'s world rotation (the joints between at rest). So a clip and its retargeted copy give
// the segment one direction, and the torso above turns with `to`'s own rotation only once.
struct TorsoSegment {
  int from = -1, to = -1;
  bool carried = false;
  Eigen::Vector3d rest_offset = Eigen::Vector3d::Zero();  // carried: from -> that joint, rest pose
  std::vector<int> chain;                                 // carried: root ... from
};

TorsoSegment torso_segment(const Skeleton& skeleton, int from, int to, int toward) {
  TorsoSegment segment{from, to, false, Eigen::Vector3d::Zero(), {}};
  if (from < 0 || to < 0) return segment;
  const std::vector<Eigen::Vector3d> rest = rest_points(skeleton);
  const double min_length = 1e-4 * std::max(rest_height(skeleton, guess_up_axis(skeleton)), 1e-12);
  auto at = [&](int j) { return rest[static_cast<std::size_t>(j)]; };
  if ((at(to) - at(from)).norm() >= min_length) return segment;
  std::vector<int> path;  // toward ... below `to`
  for (int j = toward; j >= 0 && j != to; j = skeleton.parents[static_cast<std::size_t>(j)]) path.push_back(j);
  if (toward < 0 || path.empty() || skeleton.parents[static_cast<std::size_t>(path.back())] != to) return segment;
  for (auto it = path.rbegin(); it != path.rend(); ++it)
    if ((at(*it) - at(from)).norm() >= min_length) {
      segment.carried = true;
      segment.rest_offset = at(*it) - at(from);
      for (int j = from; j >= 0; j = skeleton.parents[static_cast<std::size_t>(j)]) segment.chain.push_back(j);
      std::reverse(segment.chain.begin(), segment.chain.end());
      break;
    }
  return segment;
}

// The segment's vector at one frame (world orientation): carried, or between the joints' points.
Eigen::Vector3d torso_vector(const Motion& motion, const TorsoSegment& segment, int frame, const PointMatrix& joints) {
  if (!segment.carried) {
    return (joints.row(frame).segment<3>(3 * segment.to) - joints.row(frame).segment<3>(3 * segment.from)).transpose();
  }
  Eigen::Matrix3d world = Eigen::Matrix3d::Identity();
  for (int j : segment.chain) {
    const auto columns = rotation_columns(motion.skeleton, j);
    Eigen::Vector3d angles = Eigen::Vector3d::Zero();
    for (int a = 0; a < 3; ++a)
      if (columns[static_cast<std::size_t>(a)] >= 0) angles[a] = motion.channels(frame, columns[static_cast<std::size_t>(a)]);
    world = world * euler_to_matrix(joint_euler_order(motion.skeleton, j), angles);
  }
  return world * segment.rest_offset;
}

}  // namespace

PointMatrix joint_beat_points(const Motion& motion, bool remove_heading) {
  PointMatrix points = root_relative_joints(motion);
  if (remove_heading && motion.frame_count() > 0)
    remove_root_heading(motion, static_cast<int>(guess_world_up_axis(motion)), points);
  return points;
}

PointMatrix role_beat_points(const Motion& motion, const JointRoles& roles) {
  using R = JointRole;
  const PointMatrix joints = root_relative_joints(motion);
  const int n = motion.frame_count();
  const bool head = roles[R::head] >= 0;
  PointMatrix out = PointMatrix::Zero(n, 3 * (head ? kRoleBeatPointCount : kRoleBeatPointCount - 2));
  if (n == 0) return out;
  const int up = static_cast<int>(guess_world_up_axis(motion));
  const int h1 = (up + 1) % 3, h2 = (up + 2) % 3;
  // The torso's two segments run pelvis -> spine -> chest; a rig with only one of spine and chest has one.
  const int chest_joint = roles[R::chest] >= 0 ? roles[R::chest] : roles[R::spine];
  const int spine_joint = roles[R::chest] >= 0 ? roles[R::spine] : -1;
  const int neck_joint = roles[R::neck];
  const TorsoSegment lower_segment = torso_segment(motion.skeleton, roles[R::pelvis], spine_joint, chest_joint);
  const TorsoSegment neck_segment = torso_segment(motion.skeleton, chest_joint, neck_joint, head ? roles[R::head] : -1);
  auto at = [&](int f, int joint) { return Eigen::Vector3d(joints.row(f).segment<3>(3 * joint).transpose()); };
  Eigen::Vector3d world_up = Eigen::Vector3d::Zero();
  world_up[up] = 1.0;
  // Each direction's previous frame, the fallback of a degenerate one (two role joints at one place):
  // 0-1 torso, 2 hips, 3 shoulders, 4-11 limbs, 12-13 neck and head.
  std::array<Eigen::Vector3d, 14> previous;
  previous.fill(world_up);
  previous[2] = previous[3] = Eigen::Vector3d::Unit(h1);
  auto direction = [&](std::size_t d, const Eigen::Vector3d& v) { return previous[d] = unit_or(v, previous[d]); };
  std::array<Eigen::Vector3d, kRoleBeatPointCount> p;
  for (int f = 0; f < n; ++f) {
    const Eigen::Vector3d pelvis = at(f, roles[R::pelvis]);
    const Eigen::Vector3d chest = at(f, chest_joint);
    const Eigen::Vector3d spine = spine_joint >= 0 ? at(f, spine_joint) : 0.5 * (pelvis + chest);
    const Eigen::Vector3d lower = direction(0, spine_joint >= 0 ? torso_vector(motion, lower_segment, f, joints) : Eigen::Vector3d(spine - pelvis));
    const Eigen::Vector3d upper = direction(1, chest - spine);
    p[0] = Eigen::Vector3d::Zero();                                // the pelvis
    p[1] = 0.5 * kTorsoLength * (lower + upper);                   // the chest
    const Eigen::Vector3d hips = previous[2] =
        perpendicular_unit(at(f, roles[R::left_thigh]) - at(f, roles[R::right_thigh]), lower, previous[2]);
    const Eigen::Vector3d shoulders = previous[3] =
        perpendicular_unit(at(f, roles[R::left_upper_arm]) - at(f, roles[R::right_upper_arm]), upper, previous[3]);
    // A limb: its root joint k placed on the body, then two segments along the clip's bone directions
    // (directions d, d + 1).
    auto limb = [&](std::size_t k, std::size_t d, const Eigen::Vector3d& root, R a, R b, R c, double first, double second) {
      p[k] = root;
      p[k + 1] = root + first * direction(d, at(f, roles[b]) - at(f, roles[a]));
      p[k + 2] = p[k + 1] + second * direction(d + 1, at(f, roles[c]) - at(f, roles[b]));
    };
    limb(2, 4, kHipHalfWidth * hips, R::left_thigh, R::left_shin, R::left_foot, kThighLength, kShankLength);
    limb(5, 6, -kHipHalfWidth * hips, R::right_thigh, R::right_shin, R::right_foot, kThighLength, kShankLength);
    limb(8, 8, p[1] + kShoulderHalfWidth * shoulders, R::left_upper_arm, R::left_forearm, R::left_hand, kUpperArmLength,
         kForearmLength);
    limb(11, 10, p[1] - kShoulderHalfWidth * shoulders, R::right_upper_arm, R::right_forearm, R::right_hand,
         kUpperArmLength, kForearmLength);
    p[14] = 0.5 * kTorsoLength * lower;  // the spine, halfway up the torso
    if (head) {
      const Eigen::Vector3d top = at(f, roles[R::head]);
      const Eigen::Vector3d neck = neck_joint >= 0 ? at(f, neck_joint) : 0.5 * (chest + top);
      p[15] = p[1] + 0.5 * kNeckLength * direction(12, neck_joint >= 0 ? torso_vector(motion, neck_segment, f, joints) : Eigen::Vector3d(neck - chest));
      p[16] = p[15] + 0.5 * kNeckLength * direction(13, top - neck);
    }
    // The heading (the hip line on the floor plane) removed: turning is not movement variance.
    const double heading = std::atan2(hips[h2], hips[h1]);
    const double c = std::cos(heading), s = std::sin(heading);
    for (int q = 0; q < static_cast<int>(out.cols() / 3); ++q) {
      const Eigen::Vector3d& v = p[static_cast<std::size_t>(q)];
      out(f, 3 * q + up) = v[up];
      out(f, 3 * q + h1) = c * v[h1] + s * v[h2];
      out(f, 3 * q + h2) = -s * v[h1] + c * v[h2];
    }
  }
  return out;
}

PointMatrix motion_beat_points(const Motion& motion, BeatPoints points) {
  if (points == BeatPoints::roles) {
    const JointRoles roles = find_joint_roles(motion.skeleton);
    if (missing_joint_roles(roles).empty()) return role_beat_points(motion, roles);
  }
  return joint_beat_points(motion);
}

MotionBeats detect_motion_beats(const Motion& motion, const MotionBeatOptions& options) {
  check_motion_beat_options(options);
  if (options.points == BeatPoints::joints) return detect_motion_beats_from_points(joint_beat_points(motion), motion.frame_time_s, options);
  MotionBeats beats = detect_motion_beats_from_points(motion_beat_points(motion, options.points), motion.frame_time_s, options);
  // The energy stays that of the rig's own joints, in its file units (the synthesizer's unit).
  beats.energy_per_beat = energy_between_beats(joint_beat_points(motion), motion.frame_time_s, beats.beat_frames);
  return beats;
}

namespace {

// The clip's principal subspace: the mean-removed points projected on the directions holding
// kKeptVariance of the variance (at least k of them). The D x D covariance, its eigen-decomposition and
// the projection run in single precision (the mean is removed first, so float keeps ~7 significant
// digits of the motion itself; the basis only has to span the motion, and the per-frame tracking runs
// in double on its output). Returns frames x r.
Eigen::MatrixXf reduced_coordinates(const Eigen::MatrixXf& centred_f, int k) {
  const int n = static_cast<int>(centred_f.rows());
  const int dims = static_cast<int>(centred_f.cols());
  Eigen::MatrixXf cov = Eigen::MatrixXf::Zero(dims, dims);
  cov.selfadjointView<Eigen::Lower>().rankUpdate(centred_f.transpose(), 1.0f / static_cast<float>(n));
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXf> es(cov);
  const VectorXd eig = es.eigenvalues().cast<double>();  // ascending
  const double total = std::max(eig.sum(), 0.0);
  int r = 0;
  double kept = 0.0;
  while (r < dims && (kept < kKeptVariance * total || r < k)) kept += std::max(eig[dims - 1 - r++], 0.0);
  Eigen::MatrixXf basis(dims, r);
  for (int j = 0; j < r; ++j) basis.col(j) = es.eigenvectors().col(dims - 1 - j);
  return centred_f * basis;
}

// The ST-PCA window per frame, as half-widths in frames: fixed (window_s > 0) or the local mean period
// (automatic_half_widths). window_s is set to the window used (automatic: twice the median half-width).
std::vector<double> window_half_widths(const Eigen::MatrixXf& z, double frame_time_s, const MotionBeatOptions& o,
                                       double& window_s) {
  const int n = static_cast<int>(z.rows());
  window_s = o.window_s;
  if (window_s > 0.0)
    return std::vector<double>(static_cast<std::size_t>(n),
                               std::clamp(seconds_to_frames(window_s / 2.0, frame_time_s), 1.0, static_cast<double>(n)));
  std::vector<double> halves = automatic_half_widths(z, frame_time_s, o);
  std::vector<double> sorted = halves;
  std::nth_element(sorted.begin(), sorted.begin() + n / 2, sorted.end());
  window_s = 2.0 * frames_to_seconds(sorted[static_cast<std::size_t>(n / 2)], frame_time_s);
  return halves;
}

// The PC curves of the clip (columns PC1..k): ST-PCA's connected curves or, for global_pca, the
// coordinates on the global principal directions. Sets the reported window for stpca.
MatrixXd principal_curves(const Eigen::MatrixXf& centred_f, double frame_time_s, const MotionBeatOptions& o, int k,
                          MotionBeats& beats, double& window_s) {
  const int n = static_cast<int>(centred_f.rows());
  const Eigen::MatrixXf z = reduced_coordinates(centred_f, k);  // frames x r
  const int r = static_cast<int>(z.cols());
  const std::vector<double> halves = window_half_widths(z, frame_time_s, o, window_s);
  if (o.method == BeatMethod::global_pca) return z.leftCols(k).cast<double>();
  beats.window_s = window_s;
  beats.frame_windows_s.resize(n);
  for (int t = 0; t < n; ++t)
    beats.frame_windows_s[t] = 2.0 * frames_to_seconds(halves[static_cast<std::size_t>(t)], frame_time_s);
  MatrixXd zt(padded_length(r), n);
  zt.topRows(r) = z.transpose().cast<double>();
  zt.bottomRows(zt.rows() - r).setZero();
  return stpca_curves(zt, r, k, halves);
}

// Component choice among the curves (see the header): PC1 unless a higher PC's confidence is higher by
// component_margin, or the forced component. Sets beats.component.
ComponentResult choose_component(const MatrixXd& curves, double frame_time_s, double window_s,
                                 const MotionBeatOptions& o, double scale, MotionBeats& beats) {
  const int k = static_cast<int>(curves.cols());
  const int first = o.component > 0 ? std::min(o.component, k) - 1 : 0;
  const int last = o.component > 0 ? first : k - 1;
  ComponentResult chosen;
  for (int j = first; j <= last; ++j) {
    ComponentResult candidate = analyse_curve(curves.col(j), frame_time_s, o.smoothing * window_s,
                                              kDetrendWindows * window_s, o, scale, false);
    if (j == first || candidate.grid.confidence > chosen.grid.confidence + o.component_margin) {
      chosen = std::move(candidate);
      beats.component = j + 1;
    }
  }
  return chosen;
}

// Stages 1-3 for one method: the curve of the chosen component, its coarse beats and its whole-clip grid.
ComponentResult coarse_beats(const PointMatrix& points, double frame_time_s, const MotionBeatOptions& o,
                             MotionBeats& beats) {
  const int n = static_cast<int>(points.rows());
  const int dims = static_cast<int>(points.cols());
  const Eigen::RowVectorXd mean = points.colwise().mean();
  // Mean-removed points in single precision (see reduced_coordinates); no double copy.
  const Eigen::MatrixXf centred_f = (points.rowwise() - mean).cast<float>();
  // The clip's size, for the still-clip threshold only: from the double points in storage order
  // (vectorized), not the float copy.
  const double scale = std::sqrt((points.rowwise() - mean).squaredNorm() / n) + std::sqrt(mean.squaredNorm());
  if (o.method == BeatMethod::velocity)
    return analyse_curve(mean_speed(points, frame_time_s), frame_time_s, kVelocitySmoothingS,
                         kDetrendWindows * kStillWindowS, o, scale, /*minima_only=*/true);
  const int k = std::min(o.component > 0 ? o.component : o.max_component, dims);
  double window_s = 0.0;
  const MatrixXd curves = principal_curves(centred_f, frame_time_s, o, k, beats, window_s);
  return choose_component(curves, frame_time_s, window_s, o, scale, beats);
}

// Section tempi: equal sections of about section_s, each regularized on its own (one section: the
// clip's grid). Fills beats.sections; returns TB at each extremum (its section's, else the clip's).
std::vector<double> section_periods(const std::vector<Extremum>& extrema, double duration_s,
                                    const MotionBeatOptions& o, MotionBeats& beats) {
  const int section_count = std::max(1, static_cast<int>(std::lround(duration_s / o.section_s)));
  const double section_length_s = duration_s / section_count;
  std::vector<double> period_at(extrema.size(), beats.beat_period_s);
  for (int s = 0; s < section_count; ++s) {
    TempoSection section;
    section.start_s = s * section_length_s;
    section.end_s = s + 1 == section_count ? duration_s : (s + 1) * section_length_s;
    if (section_count == 1) {
      section.tempo_bpm = beats.tempo_bpm;
      section.confidence = beats.confidence;
    } else {
      std::vector<double> times;
      std::vector<int> index;
      for (int i = 0; i < static_cast<int>(extrema.size()); ++i) {
        const double time = extrema[i].time_s;
        if (time >= section.start_s && (time < section.end_s || s + 1 == section_count)) {
          times.push_back(time);
          index.push_back(i);
        }
      }
      const BeatGrid grid = regularize_beats(times, o.method != BeatMethod::velocity, o.min_tempo_bpm,
                                             o.max_tempo_bpm, section.start_s, section.end_s);
      if (grid.period_s > 0.0) {
        section.tempo_bpm = period_s_to_bpm(grid.period_s);
        section.confidence = grid.confidence;
        for (int i : index) period_at[static_cast<std::size_t>(i)] = grid.period_s;
      }
    }
    beats.sections.push_back(section);
  }
  return period_at;
}

// Mean kinetic energy of the points between consecutive beats (beat_frames increasing).
std::vector<double> energy_between_beats(const PointMatrix& points, double frame_time_s,
                                         const std::vector<int>& beat_frames) {
  std::vector<double> out;
  if (beat_frames.size() < 2) return out;
  const VectorXd energy = kinetic_energy(points, frame_time_s);
  for (std::size_t i = 0; i + 1 < beat_frames.size(); ++i) {
    const int a = beat_frames[i], b = beat_frames[i + 1];
    out.push_back(energy.segment(a, b - a).mean());
  }
  return out;
}

}  // namespace

MotionBeats detect_motion_beats_from_points(const PointMatrix& points, double frame_time_s,
                                            const MotionBeatOptions& o) {
  check_motion_beat_options(o);
  if (!(frame_time_s > 0.0) || !std::isfinite(frame_time_s))
    throw ParameterError("motion beats: frame_time_s=" + std::to_string(frame_time_s) + " must be > 0");
  if (!points.allFinite()) throw ParameterError("motion beats: the point positions contain NaN or Inf");

  MotionBeats beats;
  beats.method = o.method;
  const int n = static_cast<int>(points.rows());
  beats.curve = VectorXd::Zero(n);
  const ComponentResult chosen =
      n >= 3 && points.cols() > 0 ? coarse_beats(points, frame_time_s, o, beats) : ComponentResult{};
  if (chosen.curve.size() == n) beats.curve = chosen.curve;
  for (const Extremum& e : chosen.extrema) beats.coarse_beat_frames.push_back(e.frame);
  if (chosen.grid.period_s > 0.0) {
    beats.beat_period_s = chosen.grid.period_s;
    beats.tempo_bpm = period_s_to_bpm(chosen.grid.period_s);
    beats.confidence = chosen.grid.confidence;
  }
  const std::vector<double> period_at = section_periods(chosen.extrema, clip_duration_s(n, frame_time_s), o, beats);
  std::vector<double> extremum_times;
  for (const Extremum& e : chosen.extrema) extremum_times.push_back(e.time_s);
  if (beats.beat_period_s > 0.0)
    for (int i : track_beats(extremum_times, period_at)) {
      beats.beat_frames.push_back(chosen.extrema[i].frame);
      beats.beat_times_s.push_back(chosen.extrema[i].time_s);
    }
  beats.energy_per_beat = energy_between_beats(points, frame_time_s, beats.beat_frames);
  return beats;
}

std::vector<double> planning_beats(const MotionBeats& beats, double frame_time_s) {
  std::vector<double> times;
  for (int f : beats.coarse_beat_frames) {
    double t = frames_to_seconds(f, frame_time_s);
    for (double refined : beats.beat_times_s)
      if (std::abs(refined - t) <= frame_time_s) t = refined;
    if (times.empty() || t > times.back() + 1e-9) times.push_back(t);
  }
  if (times.size() < beats.beat_times_s.size()) return beats.beat_times_s;
  return times;
}

}  // namespace cadence::motion
