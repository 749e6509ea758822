// Motion beats by Short-Term PCA.
//
// Xu, Takagi, Yoneyama, "Motion Beat Induction by Short-Term Principal Component Analysis" (KDDI R&D,
// H-039), with the beat regularization of Kim, Park, Shin, "Rhythmic-motion synthesis based on
// motion-beat analysis", ACM TOG 22(3), 2003. The method, and where we depart from the paper:
//
//  1. Joint positions by forward kinematics relative to the root joint (root translation removed), as
//     the paper's stage (1). Departure (detect_motion_beats on a Motion): the root's heading about the
//     up axis is removed too (motion_beat_points), so a dancer's spins and turns are not movement
//     variance; this is the body rotation that hides the beat in the paper's Charleston 93_06. The points
//     entry detect_motion_beats_from_points takes whatever points it is given (tests use turning roots).
//     Departure, optional (MotionBeatOptions::points = roles): instead of the rig's joints, one body of
//     role joints with standard segment lengths (role_beat_points), so that one motion on two rigs gives
//     the same beats (figures: docs/motion-beats.md).
//  2. Short-Term PCA. The paper splits the clip into fixed non-overlapping windows (60 frames = 0.5 s
//     at 120 fps) and joins the windows' first-PC curves by reversal (v1 . v1_prev < 0) and shifting.
//     Departure: the window is a true sliding window CENTRED ON EVERY FRAME, in seconds (so 30, 60 and
//     120 fps clips get the same window), of fractional length (the edge frames weighted by the
//     fraction). Departure: by default (`window_s` = 0) its length is not a constant but, at each frame,
//     one local mean period of the motion, T = 2 pi sigma_x / sigma_v (Rice's formula: one cycle of a
//     sinusoid), over the frames within one T either side (two passes from the clip's T),
//     clamped to 0.4-4 s; its median is reported as `window_s` and sets the smoothing and detrending
//     below. Why: every fixed window is wrong for some speed. A window shorter than about one beat sees
//     a piece of a limb's loop, not a back-and-forth, so its PC1 turns with the path and the curve loses
//     the extrema, and on dances the coarse beats, and so the tempo, move with the window (octave jumps).
//     A window in the motion's own time unit makes the detector speed-equivariant by construction (a
//     clip played at 0.8x gets a window 1.25x longer), and local, so a dance synthesized from pieces of a
//     long take gets the windows of those pieces (a whole-take T is set by the take's slowest changes).
//     Measured effects of these choices: docs/motion-beats.md.
//     `window_s` > 0 fixes the window (the paper: 0.5 s). The connected curve is the
//     limit of the paper's reverse-and-shift joining for a window that advances one frame: its
//     increment between frames t-1 and t is the displacement of the points projected on the local PC,
//     y(t) = y(t-1) + (x(t) - x(t-1)) . (v(t-1) + v(t)) / 2, with v(t) reversed when v(t) . v(t-1) < 0.
//     There are no window boundaries, so joining cannot create extrema (a literal implementation puts
//     most beats near a boundary and fakes a tempo of 60 / window BPM). For a window covering
//     the whole clip this is exactly global PCA. The local PCs are tracked by orthogonal iteration
//     warm-started from the previous frame (two steps per frame) on a running covariance; the PCA runs in
//     the subspace of the clip's global principal directions holding 99.9 % of the variance (exact up to
//     that remainder; far fewer dimensions than the points have). That basis (covariance,
//     eigen-decomposition, projection) is computed in single precision after removing the clip's mean;
//     the tracking runs in double.
//  3. Coarse beats: the peaks and nadirs of the connected curve (lightly smoothed: a Gaussian of
//     `smoothing` windows), kept when the curve swings back by at least `hysteresis` times its detrended
//     standard deviation (so sensor noise does not create beats; the curve std after removing a moving
//     average of 8/3 windows, 2 s at 0.75 s, so a slow drift does not raise the bar); sub-frame times by
//     parabolic interpolation.
//  4. Regularization (Kim et al. 2003): a histogram of the beat intervals (Gaussian kernel, 5 % wide, on
//     log interval) gives the dominant interval TB; a regular grid t = phase + k * TB is then fitted to
//     the coarse beats by least squares (beats within TB / 4 of the grid are inliers), tempo = 60 / TB.
//     Departure: the intervals are taken between every other extremum and halved (peak to peak and
//     nadir to nadir), which is robust to an asymmetric swing (peak->nadir != nadir->peak).
//     Departure: `beat_frames` are the coarse beats that follow the tempo (the motion's real accents, not
//     idealized grid points, so a synthesizer that warps them onto music beats moves real accents),
//     chosen by beat tracking (track_beats: the chain of coarse beats whose intervals stay closest to
//     multiples of TB, restarting after gaps) rather than as the inliers of one rigid grid: a dance's
//     phase drifts against a grid over a 15 s section, and the inliers of one grid change with any
//     small change of TB.
//
// Beyond the paper:
//  - Component choice: the paper's Charleston failure (body rotation in PC1, the beat in PC2). PC1..PC3
//    are each regularized and scored by their confidence; a higher PC replaces a lower one only when its
//    confidence is higher by `component_margin` = 0.2 (the paper's PC1 stays the default, and a
//    retimed copy of the clip does not flip to another PC on a small confidence change). `component` reports
//    the PC used (1-based).
//  - Confidence in [0, 1]: the F-measure between the coarse beats and the fitted grid (precision: share
//    of coarse beats on the grid; recall: share of the grid points over the whole clip (or section) that
//    have one, so a few regular beats in a long clip score low), times a timing factor
//    1 - mean |residual| / (TB / 4).
//  - Section tempi: the clip is cut into equal sections of about `section_s` seconds (10-20 s) and each
//    is regularized on its own (dances change tempo; the paper assumes one tempo per < 30 s). In a clip
//    with several sections, each beat is tracked with its own section's TB.
//  - What a beat is: both peaks and nadirs of the curve are beats, as in the paper. For walking, PC1 is
//    the legs' fore-aft swing, whose extremes are the left and the right foot strikes: one beat per step.
//  - Baselines: `global_pca` (the paper's Fig. 3 contrast: one PCA over the whole clip, same beat
//    extraction) and `velocity` (the AIST++ motion beat: local minima of the mean joint speed, Gaussian
//    smoothed with sigma = 1/12 s, i.e. 5 frames at 60 fps; only minima are beats).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "motion/fk.h"
#include "motion/joint_names.h"
#include "motion/motion.h"

namespace cadence::motion {

enum class BeatMethod { stpca, global_pca, velocity };

// "stpca", "global-pca", "velocity"; parse_beat_method returns false for an unknown name.
const char* beat_method_name(BeatMethod method);
bool parse_beat_method(const std::string& name, BeatMethod& out_method);

// The points the detector analyses (motion_beat_points): the rig's joints (the paper's) or the
// rig-independent body of role_beat_points.
enum class BeatPoints { joints, roles };

// "joints", "roles"; parse_beat_points returns false for an unknown name.
const char* beat_points_name(BeatPoints points);
bool parse_beat_points(const std::string& name, BeatPoints& out_points);

struct MotionBeatOptions {
  BeatMethod method = BeatMethod::stpca;
  BeatPoints points = BeatPoints::joints;  // roles: the same beats for one motion on any rig that maps
                                           // (figures: docs/motion-beats.md, docs/retargeting.md)
  double window_s = 0.0;          // ST-PCA window centred on each frame, seconds (paper: 0.5 s); 0: automatic,
                                  // one mean period of the motion (see the header comment)
  int component = 0;              // 0: choose among PC1..max_component; k >= 1: force PC k
  int max_component = 3;          // PCs scored by the automatic choice, 1..6
  double component_margin = 0.2;  // confidence a higher PC must gain over a lower one to replace it
  double smoothing = 1.0 / 18.0;  // Gaussian sigma applied to the curve before peak picking, in windows, >= 0
  double hysteresis = 0.3;        // swing needed to confirm an extremum, in detrended curve std, > 0
  double min_tempo_bpm = 30.0;    // range of the dominant interval TB, 0 < min < max
  double max_tempo_bpm = 300.0;
  double section_s = 15.0;        // target section length for section tempi, s, >= 5
};

struct TempoSection {
  double start_s = 0.0;
  double end_s = 0.0;
  double tempo_bpm = 0.0;   // 0 when the section has too few beats
  double confidence = 0.0;  // [0, 1]
};

// A regular grid fitted to beat times: t_k = phase_s + k * period_s.
struct BeatGrid {
  double period_s = 0.0;        // TB in seconds; 0 when there are too few beats
  double phase_s = 0.0;
  double confidence = 0.0;      // [0, 1], see the header comment
  std::vector<int> inliers;     // indices (into the input times) of the beats that agree with the grid
};

struct MotionBeats {
  BeatMethod method = BeatMethod::stpca;
  double tempo_bpm = 0.0;                // 60 / TB; 0 when the clip has fewer than 2 coarse beats
  double beat_period_s = 0.0;            // TB in seconds
  double confidence = 0.0;               // [0, 1]
  int component = 0;                     // PC used, 1-based (0 for the velocity method)
  double window_s = 0.0;                 // the ST-PCA window used, seconds (0 for the baselines); automatic:
                                         // the median of frame_windows_s
  Eigen::VectorXd frame_windows_s;       // stpca: the window centred on each frame, seconds (empty otherwise)
  std::vector<int> beat_frames;          // coarse beats that follow the tempo (track_beats), increasing frames
  std::vector<double> beat_times_s;      // their times, sub-frame refined, seconds from frame 0
  std::vector<int> coarse_beat_frames;   // all peaks and nadirs (minima for `velocity`)
  std::vector<TempoSection> sections;    // in time order, covering the clip
  Eigen::VectorXd curve;                 // frames: the connected PC curve (speed for `velocity`), file units
  std::vector<double> energy_per_beat;   // beat_frames.size() - 1 values: mean kinetic energy per unit mass
                                         // of the points between consecutive beats, (file units / s)^2 / 2
};

// The points detect_motion_beats analyses: with BeatPoints::roles, role_beat_points when the rig has the
// required joint roles (motion/joint_names.h missing_joint_roles); else joint_beat_points.
PointMatrix motion_beat_points(const Motion& motion, BeatPoints points = BeatPoints::joints);

// The paper's points: the joints by FK relative to the root, without End Sites (frames x 3 * joints,
// file units), and with `remove_heading` each frame turned about the up axis (guess_world_up_axis) by
// minus the root's heading, so turning on the spot or on a circle is not movement variance.
PointMatrix joint_beat_points(const Motion& motion, bool remove_heading = true);

// A rig-independent body: kRoleBeatPointCount points (15 without a head role), frames x 3 * points, in
// body heights, relative to the pelvis, in this order: the pelvis, the chest, per leg (left, right) the
// hip, knee and ankle, per arm (left, right) the shoulder, elbow and wrist, the spine, the neck and the
// head. They are placed with fixed segment lengths (anthropometric fractions of the height) along the
// clip's world directions between its role joints: the torso's two halves along pelvis -> spine and
// spine -> chest (one direction without a spine role), the neck and head along chest -> neck -> head
// (without a neck role, halfway); a segment whose end joint sits at its start's place (cgspeed's
// LowerBack at the Hips, Neck at Spine1) points along the rest offset to the next joint elsewhere,
// turned by the start joint's world rotation, as the retarget carries such a bone; the hips and the
// shoulders on the lines between the left and right thighs and upper arms, made perpendicular to the
// lower and the upper torso; each limb segment along the direction between its two role joints. Each
// frame is turned about the world up axis (guess_world_up_axis) by minus the heading of the hip line.
// The same motion on two rigs (another skeleton, proportions, joint count, units, rest pose) gives the
// same points up to what the rigs can hold. Requires the roles missing_joint_roles checks; a degenerate
// direction (two role joints at one place) keeps the previous frame's.
constexpr int kRoleBeatPointCount = 17;
PointMatrix role_beat_points(const Motion& motion, const JointRoles& roles);

// Throws ParameterError naming the first option out of range.
void check_motion_beat_options(const MotionBeatOptions& options);

// Beats of a clip: detect_motion_beats_from_points on motion_beat_points(motion, options.points), with
// energy_per_beat from joint_beat_points (the rig's joints, file units) in either case.
// Throws ParameterError for options out of range.
MotionBeats detect_motion_beats(const Motion& motion, const MotionBeatOptions& options = {});

// Beats from root-relative point positions: frames x (3 * points), as motion_beat_points or
// forward_kinematics with FkOptions{.relative_to_root = true} return; frame_time_s > 0. Throws ParameterError for bad options,
// a non-positive frame time or non-finite points. Clips with fewer than 3 frames give no beats.
MotionBeats detect_motion_beats_from_points(const PointMatrix& relative_points, double frame_time_s,
                                            const MotionBeatOptions& options = {});

// The beats of a coarse-beat sequence that follow the tempo: the chain of beats (increasing times t,
// seconds) that maximizes one point per beat minus the cost of each interval's deviation from k * TB
// (k = 1..3 grid points, 30 * log(interval / (k TB))^2 + 0.5 (k - 1), at most 1.5), where a chain may
// restart after a gap at cost 1.5 and beats closer than 0.6 TB are never both kept. period_s[i] is TB
// at beat i (> 0; the section's). Returns indices into t, increasing. Throws ParameterError when the
// sizes differ.
std::vector<int> track_beats(const std::vector<double>& t, const std::vector<double>& period_s);

// The motion beats a synthesizer plans with: every extremum the detector found (coarse_beat_frames,
// the motion's real accents, not only those that follow its tempo), at the sub-frame time of beat_times_s
// where the two agree within a frame; beat_times_s itself when that list would be shorter. Denser than
// beat_times_s on irregular dances, which gives a planner more ways to meet a speed bound. Seconds from
// frame 0, increasing.
std::vector<double> planning_beats(const MotionBeats& beats, double frame_time_s);

// Kim et al. regularization on beat times (seconds, increasing). `alternating`: the beats alternate
// peak/nadir, so intervals are taken between every other beat and halved. Fewer than 2 beats, or no
// interval in [60 / max_tempo_bpm, 60 / min_tempo_bpm], give period_s == 0. When span_end_s >
// span_begin_s, the confidence's recall counts the grid points of that whole span (the clip or section),
// else those between the first and the last beat.
BeatGrid regularize_beats(const std::vector<double>& beat_times_s, bool alternating, double min_tempo_bpm,
                          double max_tempo_bpm, double span_begin_s = 0.0, double span_end_s = 0.0);

}  // namespace cadence::motion
