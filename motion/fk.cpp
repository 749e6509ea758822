#include "motion/fk.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#if CADENCE_HAVE_LIBMVEC
#include <immintrin.h>
#endif

#include "motion/rotation.h"

namespace cadence::motion {

namespace {

// sin and cos of `count` angles (a multiple of kAnglePacket; the buffers are padded). All rotation
// channels of a frame go through one call, apart from the dependent matrix chain: they are the bulk of
// the FK cost. With glibc's libmvec on x86-64 the vector variants run 2 (SSE2) or 4 (AVX2, picked at
// run time) angles at once, within 4 ulp of std::sin / std::cos; elsewhere the scalar functions.
constexpr std::size_t kAnglePacket = 4;
using SinCosKernel = void (*)(const double* angles, double* sines, double* cosines, std::size_t count);

[[maybe_unused]] void sincos_scalar(const double* angles, double* sines, double* cosines, std::size_t count) {
  for (std::size_t i = 0; i < count; ++i) {
    sines[i] = std::sin(angles[i]);
    cosines[i] = std::cos(angles[i]);
  }
}

#if CADENCE_HAVE_LIBMVEC
// glibc's vector ABI names (x86-64 Vector Function ABI: b = SSE2, d = AVX2; N2/N4 lanes).
extern "C" __m128d mvec_sin_sse2(__m128d) __asm__("_ZGVbN2v_sin");
extern "C" __m128d mvec_cos_sse2(__m128d) __asm__("_ZGVbN2v_cos");
extern "C" __attribute__((target("avx2"))) __m256d mvec_sin_avx2(__m256d) __asm__("_ZGVdN4v_sin");
extern "C" __attribute__((target("avx2"))) __m256d mvec_cos_avx2(__m256d) __asm__("_ZGVdN4v_cos");

void sincos_sse2(const double* angles, double* sines, double* cosines, std::size_t count) {
  for (std::size_t i = 0; i < count; i += 2) {
    const __m128d x = _mm_loadu_pd(angles + i);
    _mm_storeu_pd(sines + i, mvec_sin_sse2(x));
    _mm_storeu_pd(cosines + i, mvec_cos_sse2(x));
  }
}

__attribute__((target("avx2"))) void sincos_avx2(const double* angles, double* sines, double* cosines,
                                                 std::size_t count) {
  for (std::size_t i = 0; i < count; i += 4) {
    const __m256d x = _mm256_loadu_pd(angles + i);
    _mm256_storeu_pd(sines + i, mvec_sin_avx2(x));
    _mm256_storeu_pd(cosines + i, mvec_cos_avx2(x));
  }
}
#endif

SinCosKernel pick_sincos() {
#if CADENCE_HAVE_LIBMVEC
  __builtin_cpu_init();  // in case the first FK runs before the constructors that would do it
  return __builtin_cpu_supports("avx2") ? sincos_avx2 : sincos_sse2;
#else
  return sincos_scalar;
#endif
}

// Picked on first use, so that no other static initializer can see it unset.
void batch_sincos(const double* angles, double* sines, double* cosines, std::size_t count) {
  static const SinCosKernel kernel = pick_sincos();
  kernel(angles, sines, cosines, count);
}

// One rotation of a joint: W <- W * R_axis(angle), with the angle's sin/cos at `slot` of the frame's
// arrays. For the two axes p, q after `axis` (cyclically), column p of W (column-major) becomes
// c*Wp + s*Wq and column q becomes -s*Wp + c*Wq; p_offset and q_offset are 3p and 3q.
struct RotationStep {
  int slot = 0;
  int p_offset = 0;
  int q_offset = 0;
};

// One joint of the FK loop, flattened from the Skeleton so the per-frame kernel touches no std::vector
// of channels: parent, OFFSET, which frame columns replace the offset, and the rotations in order.
struct JointStep {
  int parent = -1;
  double offset[3] = {0.0, 0.0, 0.0};
  int position_column[3] = {-1, -1, -1};  // X, Y, Z; -1 keeps the OFFSET component
  bool has_position = false;
  int rotation_count = 0;
  RotationStep rotations[3];
};

struct FkPlan {
  std::vector<JointStep> joints;
  std::vector<int> rotation_columns;      // the frame-row columns whose sin/cos each frame computes
  std::vector<int> constant_columns;      // rotation columns constant over the clip (sin/cos once)
  std::size_t padded = 0;                 // rotation_columns.size() rounded up to kAnglePacket
  std::vector<double> angles, sines, cosines;  // scratch: padded, then the clip-constant slots
  std::vector<double> world_rotation;     // scratch: 9 per joint, column-major 3x3
};

// `constant`: per frame-row column, whether its value is the same in every frame of the clip (empty:
// unknown, as for a single pose; first_row then unused). A constant rotation takes its sin/cos once,
// and a constant zero rotation is the identity and is dropped (exactly: c = 1, s = 0 leave W as it
// is). Reuses the plan's storage, so rebuilding for a skeleton of the same size does not allocate.
void build_plan(const Skeleton& skeleton, FkPlan& plan, const double* first_row = nullptr,
                const std::vector<bool>& constant = {}) {
  const int joints = skeleton.joint_count();
  plan.joints.resize(static_cast<std::size_t>(joints));
  plan.rotation_columns.clear();
  plan.constant_columns.clear();
  for (int j = 0; j < joints; ++j) {
    const auto uj = static_cast<std::size_t>(j);
    JointStep& step = plan.joints[uj];
    step = JointStep{};
    step.parent = skeleton.parents[uj];
    for (int a = 0; a < 3; ++a) step.offset[a] = skeleton.offsets[uj][a];
    const auto& channels = skeleton.channels[uj];
    const int first = skeleton.first_channel[uj];
    int rotations_seen = 0;
    for (std::size_t c = 0; c < channels.size(); ++c) {
      const int column = first + static_cast<int>(c);
      const int axis = channel_axis(channels[c]);
      if (!is_rotation(channels[c])) {
        step.position_column[axis] = column;
        step.has_position = true;
        continue;
      }
      if (rotations_seen++ >= 3) continue;  // as joint_euler_order: the first three
      const bool fixed = !constant.empty() && constant[static_cast<std::size_t>(column)];
      if (fixed && first_row[column] == 0.0) continue;
      RotationStep& rotation = step.rotations[step.rotation_count++];
      rotation.p_offset = 3 * ((axis + 1) % 3);
      rotation.q_offset = 3 * ((axis + 2) % 3);
      // Constant slots follow the per-frame ones; until their start is known, they count down from -1.
      if (fixed) {
        plan.constant_columns.push_back(column);
        rotation.slot = -static_cast<int>(plan.constant_columns.size());
      } else {
        rotation.slot = static_cast<int>(plan.rotation_columns.size());
        plan.rotation_columns.push_back(column);
      }
    }
  }
  auto round_up = [](std::size_t n) { return (n + kAnglePacket - 1) / kAnglePacket * kAnglePacket; };
  plan.padded = round_up(plan.rotation_columns.size());
  const std::size_t fixed = plan.constant_columns.size();
  const std::size_t total = plan.padded + round_up(fixed);
  plan.angles.assign(total, 0.0);
  plan.sines.assign(total, 0.0);
  plan.cosines.assign(total, 0.0);
  for (JointStep& step : plan.joints)
    for (int r = 0; r < step.rotation_count; ++r)
      if (step.rotations[r].slot < 0) step.rotations[r].slot = static_cast<int>(plan.padded) - 1 - step.rotations[r].slot;
  if (fixed > 0) {
    for (std::size_t i = 0; i < fixed; ++i) plan.angles[plan.padded + i] = first_row[plan.constant_columns[i]];
    batch_sincos(plan.angles.data() + plan.padded, plan.sines.data() + plan.padded,
                 plan.cosines.data() + plan.padded, total - plan.padded);
  }
  plan.world_rotation.resize(9 * static_cast<std::size_t>(joints));
}

void run_plan(const Skeleton& skeleton, FkPlan& plan, const double* frame_row, const FkOptions& options,
              double* out_xyz) {
  const std::size_t rotations = plan.rotation_columns.size();
  const int* columns = plan.rotation_columns.data();
  double* angles = plan.angles.data();
  for (std::size_t r = 0; r < rotations; ++r) angles[r] = frame_row[columns[r]];
  batch_sincos(angles, plan.sines.data(), plan.cosines.data(), plan.padded);
  const double* sines = plan.sines.data();
  const double* cosines = plan.cosines.data();
  const int joints = static_cast<int>(plan.joints.size());
  double* world = plan.world_rotation.data();
  for (int j = 0; j < joints; ++j) {
    const JointStep& step = plan.joints[static_cast<std::size_t>(j)];
    double t[3] = {step.offset[0], step.offset[1], step.offset[2]};
    if (step.has_position)
      for (int a = 0; a < 3; ++a)
        if (step.position_column[a] >= 0) t[a] = frame_row[step.position_column[a]];
    double* w = world + 9 * j;
    double* p = out_xyz + 3 * j;
    if (step.parent < 0) {
      for (int k = 0; k < 9; ++k) w[k] = (k % 4 == 0) ? 1.0 : 0.0;
      p[0] = t[0];
      p[1] = t[1];
      p[2] = t[2];
    } else {
      const double* wp = world + 9 * step.parent;
      const double* pp = out_xyz + 3 * step.parent;
      for (int r = 0; r < 3; ++r) p[r] = pp[r] + wp[r] * t[0] + wp[3 + r] * t[1] + wp[6 + r] * t[2];
      for (int k = 0; k < 9; ++k) w[k] = wp[k];
    }
    for (int r = 0; r < step.rotation_count; ++r) {
      const RotationStep& rotation = step.rotations[r];
      const double s = sines[rotation.slot], c = cosines[rotation.slot];
      double* wp = w + rotation.p_offset;
      double* wq = w + rotation.q_offset;
      for (int e = 0; e < 3; ++e) {
        const double a = wp[e], b = wq[e];
        wp[e] = c * a + s * b;
        wq[e] = c * b - s * a;
      }
    }
  }
  int points = joints;
  if (options.include_end_sites) {
    for (const EndSite& site : skeleton.end_sites) {
      const double* w = world + 9 * site.parent;
      const double* pp = out_xyz + 3 * site.parent;
      double* p = out_xyz + 3 * points;
      for (int r = 0; r < 3; ++r)
        p[r] = pp[r] + w[r] * site.offset[0] + w[3 + r] * site.offset[1] + w[6 + r] * site.offset[2];
      ++points;
    }
  }
  if (options.relative_to_root && joints > 0) {
    const double root[3] = {out_xyz[0], out_xyz[1], out_xyz[2]};
    for (int q = 0; q < points; ++q)
      for (int r = 0; r < 3; ++r) out_xyz[3 * q + r] -= root[r];
  }
}

// Four frames at once: the same joint chain as run_plan with each value a vector of four doubles
// (the GCC/Clang vector extension), frame i in lane i. Lane by lane these are exactly run_plan's
// operations in run_plan's order, so the positions are bit-identical to the one-frame kernel (and to
// pose_points); only the instruction count drops. Cloned for AVX2 (one register per vector).
constexpr int kLanes = 4;
typedef double Lanes __attribute__((vector_size(kLanes * sizeof(double))));
// Storage for Lanes: the AVX2 clone assumes 32-byte alignment, which the default build's alignof
// (16) would not give a std::vector; the explicit alignas does.
struct alignas(kLanes * sizeof(double)) LaneStore {
  Lanes v;
};

struct LanePlan {
  std::vector<double> angles, sines, cosines;  // kLanes per slot, lane-minor
  std::vector<LaneStore> world;                // 9 per joint
  std::vector<LaneStore> xyz;                  // 3 per point
};

void build_lanes(const FkPlan& plan, LanePlan& lanes) {
  const std::size_t slots = plan.sines.size();
  lanes.angles.assign(kLanes * slots, 0.0);
  lanes.sines.assign(kLanes * slots, 0.0);
  lanes.cosines.assign(kLanes * slots, 0.0);
  // Clip-constant slots (after plan.padded) hold the same sin/cos in every lane.
  for (std::size_t slot = plan.padded; slot < slots; ++slot)
    for (int lane = 0; lane < kLanes; ++lane) {
      lanes.sines[kLanes * slot + static_cast<std::size_t>(lane)] = plan.sines[slot];
      lanes.cosines[kLanes * slot + static_cast<std::size_t>(lane)] = plan.cosines[slot];
    }
  lanes.world.resize(9 * plan.joints.size());
}

__attribute__((target_clones("avx2", "default"))) void run_plan_lanes(const Skeleton& skeleton, const FkPlan& plan,
                                                                    LanePlan& lanes, const double* const* rows,
                                                                    const FkOptions& options, double* const* out_xyz) {
  const std::size_t rotations = plan.rotation_columns.size();
  double* angles = lanes.angles.data();
  for (std::size_t r = 0; r < rotations; ++r)
    for (int lane = 0; lane < kLanes; ++lane) angles[kLanes * r + static_cast<std::size_t>(lane)] = rows[lane][plan.rotation_columns[r]];
  batch_sincos(angles, lanes.sines.data(), lanes.cosines.data(), kLanes * rotations);
  const int joints = static_cast<int>(plan.joints.size());
  const int points = joints + (options.include_end_sites ? static_cast<int>(skeleton.end_sites.size()) : 0);
  lanes.xyz.resize(3 * static_cast<std::size_t>(points));
  LaneStore* world = lanes.world.data();
  LaneStore* xyz = lanes.xyz.data();
  for (int j = 0; j < joints; ++j) {
    const JointStep& step = plan.joints[static_cast<std::size_t>(j)];
    Lanes t[3] = {};
    for (int a = 0; a < 3; ++a) {
      const int column = step.position_column[a];
      for (int lane = 0; lane < kLanes; ++lane) t[a][lane] = column >= 0 ? rows[lane][column] : step.offset[a];
    }
    LaneStore* w = world + 9 * j;
    LaneStore* p = xyz + 3 * j;
    if (step.parent < 0) {
      for (int k = 0; k < 9; ++k) w[k].v = Lanes{} + ((k % 4 == 0) ? 1.0 : 0.0);
      p[0].v = t[0];
      p[1].v = t[1];
      p[2].v = t[2];
    } else {
      const LaneStore* wp = world + 9 * step.parent;
      const LaneStore* pp = xyz + 3 * step.parent;
      for (int r = 0; r < 3; ++r) p[r].v = pp[r].v + wp[r].v * t[0] + wp[3 + r].v * t[1] + wp[6 + r].v * t[2];
      for (int k = 0; k < 9; ++k) w[k].v = wp[k].v;
    }
    for (int r = 0; r < step.rotation_count; ++r) {
      const RotationStep& rotation = step.rotations[r];
      Lanes s, c;
      std::memcpy(&s, lanes.sines.data() + kLanes * static_cast<std::size_t>(rotation.slot), sizeof s);
      std::memcpy(&c, lanes.cosines.data() + kLanes * static_cast<std::size_t>(rotation.slot), sizeof c);
      LaneStore* wp = w + rotation.p_offset;
      LaneStore* wq = w + rotation.q_offset;
      for (int e = 0; e < 3; ++e) {
        const Lanes a = wp[e].v, b = wq[e].v;
        wp[e].v = c * a + s * b;
        wq[e].v = c * b - s * a;
      }
    }
  }
  if (options.include_end_sites) {
    int q = joints;
    for (const EndSite& site : skeleton.end_sites) {
      const LaneStore* w = world + 9 * site.parent;
      const LaneStore* pp = xyz + 3 * site.parent;
      LaneStore* p = xyz + 3 * q++;
      for (int r = 0; r < 3; ++r)
        p[r].v = pp[r].v + w[r].v * site.offset[0] + w[3 + r].v * site.offset[1] + w[6 + r].v * site.offset[2];
    }
  }
  if (options.relative_to_root && joints > 0) {
    const Lanes root[3] = {xyz[0].v, xyz[1].v, xyz[2].v};
    for (int q = 0; q < points; ++q)
      for (int r = 0; r < 3; ++r) xyz[3 * q + r].v -= root[r];
  }
  for (int lane = 0; lane < kLanes; ++lane) {
    double* out = out_xyz[lane];
    for (int i = 0; i < 3 * points; ++i) out[i] = xyz[i].v[lane];
  }
}

}  // namespace

int fk_point_count(const Skeleton& skeleton, const FkOptions& options) {
  return skeleton.joint_count() + (options.include_end_sites ? static_cast<int>(skeleton.end_sites.size()) : 0);
}

PointMatrix forward_kinematics(const Motion& motion, const FkOptions& options) {
  const int frames = motion.frame_count();
  const int points = fk_point_count(motion.skeleton, options);
  PointMatrix out(frames, 3 * points);
  if (frames == 0 || motion.skeleton.joint_count() == 0) return out;
  // Channels that never change (unanimated fingers, toes, zeroed axes) take their sin/cos once.
  // The columns still constant are kept in a list that shrinks as frames are read: after a frame or two
  // only the truly constant ones are compared.
  const int columns = static_cast<int>(motion.channels.cols());
  const double* first_row = motion.channels.row(0).data();
  std::vector<int> still(static_cast<std::size_t>(columns));
  for (int c = 0; c < columns; ++c) still[static_cast<std::size_t>(c)] = c;
  for (int f = 1; f < frames && !still.empty(); ++f) {
    const double* row = motion.channels.row(f).data();
    std::size_t kept = 0;
    for (const int c : still)
      if (row[c] == first_row[c]) still[kept++] = c;
    still.resize(kept);
  }
  std::vector<bool> constant(static_cast<std::size_t>(columns), false);
  for (const int c : still) constant[static_cast<std::size_t>(c)] = true;
  FkPlan plan;
  build_plan(motion.skeleton, plan, first_row, constant);
  LanePlan lanes;
  build_lanes(plan, lanes);
  int f = 0;
  for (; f + kLanes <= frames; f += kLanes) {
    const double* rows[kLanes];
    double* outs[kLanes];
    for (int lane = 0; lane < kLanes; ++lane) {
      rows[lane] = motion.channels.row(f + lane).data();
      outs[lane] = out.row(f + lane).data();
    }
    run_plan_lanes(motion.skeleton, plan, lanes, rows, options, outs);
  }
  for (; f < frames; ++f) run_plan(motion.skeleton, plan, motion.channels.row(f).data(), options, out.row(f).data());
  return out;
}

void pose_points(const Skeleton& skeleton, const double* frame_row, const FkOptions& options, double* out_xyz) {
  if (skeleton.joint_count() == 0) return;
  // Scratch reused across calls on this thread: no allocation once it has grown to the skeleton's size.
  thread_local FkPlan plan;
  build_plan(skeleton, plan);
  run_plan(skeleton, plan, frame_row, options, out_xyz);
}

Axis guess_world_up_axis(const Motion& motion) {
  const Skeleton& skeleton = motion.skeleton;
  const int frames = motion.frame_count();
  const int joints = skeleton.joint_count();
  if (frames == 0 || joints == 0) return guess_up_axis(skeleton);
  constexpr int kMaxSamples = 64;
  const int samples = std::min(frames, kMaxSamples);
  const std::vector<int> part = torso_and_legs(skeleton);
  FkOptions options;
  options.include_end_sites = false;
  // The sampled frames' points, four frames per run_plan_lanes call (bit-identical to run_plan).
  const std::size_t stride = 3 * static_cast<std::size_t>(joints);
  std::vector<double> sampled(stride * static_cast<std::size_t>(samples));
  FkPlan plan;
  build_plan(skeleton, plan);
  LanePlan lanes;
  build_lanes(plan, lanes);
  auto sample_frame = [&](int s) {
    return samples == 1 ? 0 : static_cast<int>(static_cast<long>(s) * (frames - 1) / (samples - 1));
  };
  int s0 = 0;
  for (; s0 + kLanes <= samples; s0 += kLanes) {
    const double* rows[kLanes];
    double* outs[kLanes];
    for (int lane = 0; lane < kLanes; ++lane) {
      rows[lane] = motion.channels.row(sample_frame(s0 + lane)).data();
      outs[lane] = sampled.data() + stride * static_cast<std::size_t>(s0 + lane);
    }
    run_plan_lanes(skeleton, plan, lanes, rows, options, outs);
  }
  for (; s0 < samples; ++s0)
    run_plan(skeleton, plan, motion.channels.row(sample_frame(s0)).data(), options,
             sampled.data() + stride * static_cast<std::size_t>(s0));
  Eigen::Vector3d direction_sum = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> extents;
  bool split = false;
  for (int s = 0; s < samples; ++s) {
    const double* xyz = sampled.data() + stride * static_cast<std::size_t>(s);
    Eigen::Vector3d torso = Eigen::Vector3d::Zero(), legs = Eigen::Vector3d::Zero();
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
    int torso_n = 0, legs_n = 0;
    for (int j = 0; j < joints; ++j) {
      const Eigen::Vector3d p(xyz[3 * static_cast<std::size_t>(j)], xyz[3 * static_cast<std::size_t>(j) + 1],
                              xyz[3 * static_cast<std::size_t>(j) + 2]);
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
      if (part[static_cast<std::size_t>(j)] > 0) {
        torso += p;
        ++torso_n;
      } else if (part[static_cast<std::size_t>(j)] < 0) {
        legs += p;
        ++legs_n;
      }
    }
    extents.push_back(hi - lo);
    if (torso_n > 0 && legs_n > 0) {
      const Eigen::Vector3d d = torso / torso_n - legs / legs_n;
      if (d.norm() > 0.0) {
        direction_sum += d.normalized();
        split = true;
      }
    }
  }
  if (split && direction_sum.norm() > 0.0) return static_cast<Axis>(dominant_axis(direction_sum));
  Eigen::Vector3d median_extent;
  for (int a = 0; a < 3; ++a) {
    std::vector<double> values;
    for (const auto& e : extents) values.push_back(e[a]);
    std::nth_element(values.begin(), values.begin() + static_cast<long>(values.size() / 2), values.end());
    median_extent[a] = values[values.size() / 2];
  }
  return static_cast<Axis>(dominant_axis(median_extent));
}

}  // namespace cadence::motion
