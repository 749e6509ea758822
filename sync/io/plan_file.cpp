#include "sync/io/plan_file.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/error.h"
#include "core/units.h"

namespace cadence::sync {

using nlohmann::json;

namespace {

// The keys the writer and the reader share.
namespace key {
constexpr const char* schema = "schema";
constexpr const char* schema_version = "schema_version";
constexpr const char* speed_band = "speed_band";
constexpr const char* segments = "segments";
constexpr const char* clip = "clip";
constexpr const char* source_first_frame = "source_first_frame";
constexpr const char* source_last_frame = "source_last_frame";
constexpr const char* music_beat_first = "music_beat_first";
constexpr const char* music_beat_last = "music_beat_last";
constexpr const char* output_start_s = "output_start_s";
constexpr const char* output_end_s = "output_end_s";
constexpr const char* music_beat_times_s = "music_beat_times_s";
constexpr const char* speed_ratios = "speed_ratios";
constexpr const char* transitions = "transitions";
constexpr const char* cost = "cost";
constexpr const char* junction_bound = "junction_bound";
constexpr const char* junction_times_s = "junction_times_s";
constexpr const char* window_s = "window_s";
constexpr const char* source_p99_acceleration = "source_p99_acceleration";
}  // namespace key

nlohmann::json variety_json(const VarietyMetrics& v, const std::vector<BeatClip>& clips, const DancePlan& plan) {
  return {{"measured", "over the output frames: clips played, the largest share from one clip, the share whose "
                       "source frame an earlier segment already played, the longest run of such frames"},
          {"clips_in_band", plan.band.clips_in_band},
          {"source_s_in_band", plan.band.source_s_in_band},
          {"variety_weight", plan.variety_weight},
          {"distinct_clips", v.distinct_clips},
          {"top_clip", v.top_clip >= 0 ? nlohmann::json(clips[static_cast<std::size_t>(v.top_clip)].name) : nlohmann::json(nullptr)},
          {"top_clip_share", v.top_clip_share},
          {"repeated_source_share", v.repeated_source_share},
          {"longest_repeat_s", v.longest_repeat_s}};
}

// The feet held across transition `transition` and how each was carried over it (JunctionFootMove).
nlohmann::json foot_moves_json(const DanceResult& result, int transition) {
  nlohmann::json out = nlohmann::json::array();
  for (const JunctionFootMove& m : result.foot_moves)
    if (m.transition == transition)
      out.push_back({{"foot", m.foot},
                     {"move", m.move},
                     {"distance_m", m.distance_m},
                     {"start_s", m.start_s},
                     {"over_s", m.over_s},
                     {"speed_m_s", std::isfinite(m.speed_m_s) ? nlohmann::json(m.speed_m_s) : nlohmann::json(nullptr)}});
  return out;
}

}  // namespace

std::string dance_plan_json(const DanceResult& result, const MusicBeats& music, const PlanJsonContext& context) {
  const auto& clips = result.database.clips;
  json segments = json::array();
  for (std::size_t i = 0; i < result.plan.segments.size(); ++i) {
    const PlanSegment& seg = result.plan.segments[i];
    const RenderedSegment& r = result.segments[i];
    const BeatClip& clip = clips[static_cast<std::size_t>(seg.clip)];
    json beat_times = json::array();
    for (int b : seg.source_beats) beat_times.push_back(clip.beat_times_s[static_cast<std::size_t>(b)]);
    json music_times = json::array();
    for (int b : seg.music_beats) music_times.push_back(music.beat_times_s[static_cast<std::size_t>(b)]);
    segments.push_back({{key::clip, clip.name},
                        {key::source_first_frame, source_frame_at(r, clip.motion, r.start_s)},
                        {key::source_last_frame, source_frame_at(r, clip.motion, r.end_s)},
                        {"source_beats", seg.source_beats},
                        {"source_beat_times_s", beat_times},
                        {key::music_beat_first, seg.music_beats.front()},
                        {key::music_beat_last, seg.music_beats.back()},
                        {"music_beats", seg.music_beats},
                        {key::music_beat_times_s, music_times},
                        {key::output_start_s, r.start_s},
                        {key::output_end_s, r.end_s},
                        {key::speed_ratios, seg.speed_ratios},
                        {"instant_speed_min", r.min_speed},
                        {"instant_speed_max", r.max_speed},
                        {"held_s", r.held_s}});
  }
  json transitions = json::array();
  for (std::size_t i = 0; i < result.plan.transitions.size(); ++i) {
    const PlanTransition& t = result.plan.transitions[i];
    const PlanSegment& from = result.plan.segments[static_cast<std::size_t>(t.from_segment)];
    const PlanSegment& to = result.plan.segments[static_cast<std::size_t>(t.from_segment) + 1];
    transitions.push_back({{"music_beat", t.music_beat},
                           {"time_s", music.beat_times_s[static_cast<std::size_t>(t.music_beat)]},
                           {"from_clip", clips[static_cast<std::size_t>(from.clip)].name},
                           {"from_source_beat", from.source_beats.back()},
                           {"to_clip", clips[static_cast<std::size_t>(to.clip)].name},
                           {"to_source_beat", to.source_beats.front()},
                           {key::cost, std::isfinite(t.cost) ? json(t.cost) : json(nullptr)},
                           {"weighted_cost", t.weighted_cost},
                           {"foot_moves", foot_moves_json(result, static_cast<int>(i))}});
  }
  json out = {{key::schema, "cadence-dance-plan"},
              {key::schema_version, 1},
              {"music", {{"path", context.music_path},
                         {"duration_s", music.duration_s},
                         {"tempo_bpm", context.music_tempo_bpm},
                         {"beat_count", music.beat_times_s.size()},
                         {"beat_times_s", music.beat_times_s}}},
              {"output", {{"path", context.output_path},
                          {"frame_time_s", result.motion.frame_time_s},
                          {"frames", result.motion.frame_count()},
                          {"duration_s", result.motion.duration_s()}}},
              {"seed", context.seed},
              {key::speed_band, {result.plan.min_speed_ratio, result.plan.max_speed_ratio}},
              {"blend_window_s", result.blend_window_s},
              {"usable_clips", json::array()},
              {"skipped", result.database.warnings},
              {"skeleton_choice", result.database.skeleton_choice},
              {"junction_blend_windows_s", result.blend_windows_s},
              {key::junction_bound, {{"measured", "peak joint acceleration within half the widest blend window / "
                                               "99th percentile of the used source clips' joint accelerations"},
                                  {"acceleration_ratio", result.junction_acceleration_ratio},
                                  {"worst_ratio", result.worst_junction_ratio},
                                  {"replans", result.replans},
                                  {key::junction_times_s, result.junction_times_s},
                                  {key::window_s, result.junction_window_s},
                                  {key::source_p99_acceleration, result.source_p99_acceleration}}},
              {"warnings", result.warnings},
              {"total_cost", result.plan.total_cost},
              {"variety", variety_json(dance_variety(result), result.database.clips, result.plan)},
              {key::segments, segments},
              {key::transitions, transitions}};
  for (const BeatClip& clip : clips) out["usable_clips"].push_back(clip.name);
  // Per usable clip, its source rig and whether it was retargeted onto the output skeleton.
  out["usable_clip_rigs"] = json::array();
  for (const BeatClip& clip : clips)
    out["usable_clip_rigs"].push_back(
        {{"rig", result.database.rigs[static_cast<std::size_t>(clip.source_rig)]}, {"retargeted", clip.retargeted}});
  json sections = json::array();
  for (std::size_t i = 0; i < music.sections.size(); ++i) {
    const MusicSection& sec = music.sections[i];
    json entry = {{"first_beat", sec.first_beat},
                  {"beat_count", sec.beat_count},
                  {"start_s", music.beat_times_s[static_cast<std::size_t>(sec.first_beat)]},
                  {"repeat_of", sec.repeat_of},
                  {"copied_beats", nullptr}};
    for (const PlanRepeat& r : result.plan.repeated_sections)
      if (r.section == static_cast<int>(i))
        entry["copied_beats"] = {{"first_beat", r.first_beat}, {"source_first_beat", r.source_first_beat}, {"beats", r.beats}};
    sections.push_back(std::move(entry));
  }
  out["music"]["sections"] = std::move(sections);
  // Whether the played material follows the music's intensity (plan.h intensity_following).
  const IntensityFollowing intensity = intensity_following(result.graph, music, result.plan);
  auto finite_or_null = [](double x) { return std::isfinite(x) ? json(x) : json(nullptr); };
  json section_intensity = json::array();
  for (std::size_t i = 0; i < intensity.section_strength.size(); ++i)
    section_intensity.push_back({{"strength_quantile", intensity.section_strength[i]},
                                 {"energy_quantile", finite_or_null(intensity.section_energy[i])},
                                 {"energy_target", i < intensity.section_target.size()
                                                       ? json(intensity.section_target[i]) : json(nullptr)}});
  out["intensity"] = {{"measured", "quantiles of the music's onset strength over its beats and of the played motion "
                                   "energy over the database's beat intervals"},
                      {"step_rank_correlation", finite_or_null(intensity.step_rank_correlation)},
                      {"sections", std::move(section_intensity)},
                      {"section_pairs", intensity.section_pairs},
                      {"section_pairs_ordered", intensity.section_pairs_ordered}};
  const JunctionPlacement placement = junction_placement(result.plan, music);
  out["junctions_on_bar_starts"] = placement.on_bar_starts;
  out["junctions_on_section_starts"] = placement.on_section_starts;
  if (!context.alignment_json.empty()) out["alignment"] = json::parse(context.alignment_json);
  return out.dump(2) + "\n";
}

MusicBeats music_beats_of(const audio::MusicAnalysis& analysis) {
  MusicBeats music{analysis.beat_times_s, analysis.beat_strength, analysis.duration_s, {}, {}};
  const std::vector<double>& beats = analysis.beat_times_s;
  for (double d : analysis.downbeat_times_s) {
    const auto it = std::lower_bound(beats.begin(), beats.end(), d - 1e-9);
    if (it != beats.end() && std::abs(*it - d) <= 1e-6) music.bar_start_beats.push_back(static_cast<int>(it - beats.begin()));
  }
  std::vector<int> index_of(analysis.sections.size(), -1);
  for (std::size_t i = 0; i < analysis.sections.size(); ++i) {
    const audio::Section& sec = analysis.sections[i];
    if (sec.beat_count == 0 || sec.first_beat + sec.beat_count > beats.size()) continue;
    index_of[i] = static_cast<int>(music.sections.size());
    const int repeat_of = sec.repeat_of >= 0 && static_cast<std::size_t>(sec.repeat_of) < i
                              ? index_of[static_cast<std::size_t>(sec.repeat_of)] : -1;
    music.sections.push_back({static_cast<int>(sec.first_beat), static_cast<int>(sec.beat_count), repeat_of});
  }
  return music;
}

namespace {

// Reading the plan JSON: every failure names the file and the field.
struct PlanReader {
  std::string path;
  [[noreturn]] void fail(const std::string& field, const std::string& message) const {
    throw ParseError(path, 0, field + ": " + message);
  }
  const json& member(const json& object, const std::string& key, const std::string& field) const {
    if (!object.is_object()) fail(field, "expected an object");
    const auto it = object.find(key);
    if (it == object.end()) fail(field + "." + key, "missing");
    return *it;
  }
  double number(const json& object, const std::string& key, const std::string& field) const {
    const json& v = member(object, key, field);
    if (v.is_null()) return kNaN;
    if (!v.is_number()) fail(field + "." + key, "expected a number, found " + std::string(v.type_name()));
    return v.get<double>();
  }
  int integer(const json& object, const std::string& key, const std::string& field) const {
    const json& v = member(object, key, field);
    if (!v.is_number_integer()) fail(field + "." + key, "expected an integer, found " + std::string(v.type_name()));
    return v.get<int>();
  }
  std::vector<double> numbers(const json& object, const std::string& key, const std::string& field) const {
    const json& v = member(object, key, field);
    if (!v.is_array()) fail(field + "." + key, "expected an array");
    std::vector<double> out;
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (!v[i].is_number()) fail(field + "." + key + "[" + std::to_string(i) + "]", "expected a number");
      out.push_back(v[i].get<double>());
    }
    return out;
  }
};

}  // namespace

ReportPlan read_report_plan(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path.string() + ": cannot open the plan");
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const PlanReader r{path.string()};
  json doc;
  try {
    doc = json::parse(text);
  } catch (const json::parse_error& e) {
    // Byte offset -> line for the message.
    const std::size_t byte = std::min<std::size_t>(e.byte, text.size());
    const auto line = static_cast<std::size_t>(std::count(text.begin(), text.begin() + static_cast<long>(byte), '\n')) + 1;
    throw ParseError(path.string(), line, std::string("not valid JSON: ") + e.what());
  }
  const json& schema = r.member(doc, key::schema, "plan");
  if (schema != "cadence-dance-plan") r.fail(key::schema, "expected \"cadence-dance-plan\"");
  if (r.integer(doc, key::schema_version, "plan") != 1) r.fail(key::schema_version, "expected 1");
  ReportPlan out;
  const std::vector<double> band = r.numbers(doc, key::speed_band, "plan");
  if (band.size() != 2 || !(band[0] > 0.0 && band[0] <= band[1])) r.fail(key::speed_band, "expected [min, max] with 0 < min <= max");
  out.band_min = band[0];
  out.band_max = band[1];
  const json& segments = r.member(doc, key::segments, "plan");
  if (!segments.is_array()) r.fail(key::segments, "expected an array");
  for (std::size_t i = 0; i < segments.size(); ++i) {
    const std::string field = "segments[" + std::to_string(i) + "]";
    const json& s = segments[i];
    ReportSegment seg;
    const json& clip = r.member(s, key::clip, field);
    if (!clip.is_string()) r.fail(field + ".clip", "expected a string");
    seg.clip = clip.get<std::string>();
    seg.source_first_frame = r.integer(s, key::source_first_frame, field);
    seg.source_last_frame = r.integer(s, key::source_last_frame, field);
    seg.first_music_beat = r.integer(s, key::music_beat_first, field);
    seg.last_music_beat = r.integer(s, key::music_beat_last, field);
    seg.start_s = r.number(s, key::output_start_s, field);
    seg.end_s = r.number(s, key::output_end_s, field);
    if (!(std::isfinite(seg.start_s) && std::isfinite(seg.end_s) && seg.start_s <= seg.end_s))
      r.fail(field, "output_start_s must be <= output_end_s, both finite");
    const std::vector<double> knots = r.numbers(s, key::music_beat_times_s, field);
    const std::vector<double> ratios = r.numbers(s, key::speed_ratios, field);
    if (!knots.empty() && ratios.size() + 1 != knots.size())
      r.fail(field + ".speed_ratios", std::to_string(ratios.size()) + " ratios for " + std::to_string(knots.size()) +
                                          " knots, expected one per knot interval");
    for (std::size_t k = 0; k < ratios.size(); ++k) out.speed.push_back({knots[k], knots[k + 1], ratios[k]});
    out.segments.push_back(seg);
  }
  const auto bound = doc.find(key::junction_bound);
  if (bound != doc.end() && bound->is_object() && bound->contains(key::junction_times_s)) {
    out.junctions.junction_times_s = r.numbers(*bound, key::junction_times_s, key::junction_bound);
    out.junctions.window_s = r.number(*bound, key::window_s, key::junction_bound);
    out.junctions.source_p99_acceleration = r.number(*bound, key::source_p99_acceleration, key::junction_bound);
  }
  const json& transitions = r.member(doc, key::transitions, "plan");
  if (!transitions.is_array()) r.fail(key::transitions, "expected an array");
  for (std::size_t i = 0; i < transitions.size() && i + 1 < out.segments.size(); ++i)
    out.segments[i + 1].transition_cost = r.number(transitions[i], key::cost, "transitions[" + std::to_string(i) + "]");
  return out;
}

}  // namespace cadence::sync
