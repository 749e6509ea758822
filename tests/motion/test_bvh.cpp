#include <catch2/catch.hpp>

#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <numbers>
#include <random>
#include <sstream>
#include <string>

#include "core/error.h"
#include "core/units.h"
#include "motion/bvh.h"
#include "motion/fk.h"
#include "test_support.h"

using namespace cadence::motion;
using cadence::test::fixture;
using Catch::Contains;

namespace {

std::string slurp(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

double deg(double degrees) { return degrees * std::numbers::pi / 180.0; }

}  // namespace

TEST_CASE("reads the two-joint fixture: hierarchy, channels in radians, frame time", "[motion][bvh]") {
  const Motion m = read_bvh(fixture("two_joint.bvh"));
  const Skeleton& s = m.skeleton;
  REQUIRE(s.joint_count() == 2);
  CHECK(s.names == std::vector<std::string>{"Hips", "Chest"});
  CHECK(s.parents == std::vector<int>{-1, 0});
  CHECK(s.offsets[1] == Eigen::Vector3d(0, 10, 0));
  CHECK(s.channels[0] == std::vector<ChannelType>{ChannelType::Xposition, ChannelType::Yposition,
                                                  ChannelType::Zposition, ChannelType::Zrotation,
                                                  ChannelType::Xrotation, ChannelType::Yrotation});
  CHECK(s.first_channel == std::vector<int>{0, 6});
  REQUIRE(s.end_sites.size() == 1);
  CHECK(s.end_sites[0].parent == 1);
  CHECK(s.end_sites[0].offset == Eigen::Vector3d(0, 5, 0));
  CHECK(m.frame_time_s == 0.0333333);
  REQUIRE(m.frame_count() == 3);
  REQUIRE(m.channels.cols() == 9);
  CHECK(m.channels(1, 0) == 1.0);   // positions stay in file units
  CHECK(m.channels(1, 3) == Approx(deg(10)));
  CHECK(m.channels(2, 8) == Approx(deg(-90)));
  CHECK(m.duration_s() == Approx(2 * 0.0333333));
}

TEST_CASE("reads every quirk: CRLF, tabs, scientific notation, no final newline", "[motion][bvh]") {
  const Motion m = read_bvh(fixture("quirks.bvh"));
  const Skeleton& s = m.skeleton;
  REQUIRE(s.joint_count() == 4);
  CHECK(s.names == std::vector<std::string>{"Root", "Arm", "Hand", "Leg"});
  CHECK(s.parents == std::vector<int>{-1, 0, 1, 0});
  CHECK(s.offsets[0] == Eigen::Vector3d(1.5, -2, 3));
  CHECK(s.offsets[2] == Eigen::Vector3d(0, 0, 0.25));
  CHECK(s.channels[2].size() == 4);
  CHECK(s.channels[3][0] == ChannelType::Xrotation);
  CHECK(s.end_sites.size() == 2);
  CHECK(s.end_sites[1].parent == 3);
  CHECK(m.frame_time_s == 0.0083333);  // leading dot, kept exactly
  REQUIRE(m.frame_count() == 2);        // the last line has no newline and is still read
  REQUIRE(m.channels.cols() == 19);
  CHECK(m.channels(1, 0) == 10.0);      // "+1.0e1"
  CHECK(m.channels(1, 1) == -2.5);      // "-2.5E+0"
  CHECK(m.channels(1, 5) == Approx(deg(150)));
  CHECK(m.channels(1, 18) == Approx(deg(30)));
  CHECK(m.channels(0, 6) == 1.0);
}

TEST_CASE("reads a 3-channel root and a joint with CHANNELS 0", "[motion][bvh]") {
  const Motion m = read_bvh(fixture("root3.bvh"));
  CHECK(m.skeleton.channel_count() == 3);
  CHECK(m.skeleton.channels[1].empty());
  const PointMatrix p = forward_kinematics(m);
  // Frame 1: root at its OFFSET (0,1,0) turned 90 degrees about Z; Fixed at (0,1,0) + Rz90 (0,2,0).
  CHECK(p(1, 3) == Approx(-2.0));
  CHECK(p(1, 4) == Approx(1.0).margin(1e-12));
  CHECK(p(1, 6) == Approx(-2.0).margin(1e-12));  // End Site: Rz90 (1,0,0) = (0,1,0)
  CHECK(p(1, 7) == Approx(2.0));
}

TEST_CASE("frame values are bit-identical to std::from_chars for every number spelling", "[motion][bvh]") {
  // The reader has an exact fast path for plain decimals; it must agree with from_chars to the bit on
  // the spellings it takes (any count of decimals, leading zeros, signs, -0) and hand the rest
  // (exponents, mantissas beyond 2^53 or 19 digits, more than 22 decimals, "1.", ".5") to from_chars.
  std::vector<std::string> tokens = {"0",        "-0",        "-0.000000", "+1.5",    "007.50",  "1.",
                                     ".5",       "-.25",      "1e3",       "-2.5E-7", "123456789012345678",
                                     "9007199254740992", "9007199254740993", "9007199254740993.0",
                                     "12345678901234567890.5", "0.1234567890123456789012345",
                                     "1.0000000000000000000001", "0.0000000000000000000001", "179.999999",
                                     "-180.000000", "1e-320", "0.30000000000000004", "12345678.5",
                                     "1234567.1234567", "-1234567.12345678", "99999999", "0.00000001",
                                     "-7.", "12345678901234567.8", "123456789.123456789", "1234567812345678",
                                     "0.1234567812345678", "-87654321.00000001", "00000000.5"};
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> value(-400.0, 400.0);
  std::uniform_int_distribution<int> decimals(0, 17);
  char buffer[64];
  for (int i = 0; i < 3000; ++i) {
    const double v = i % 3 == 0 ? value(rng) * 1e-3 : value(rng);
    const auto [end, ec] = std::to_chars(buffer, buffer + sizeof buffer, v, std::chars_format::fixed, decimals(rng));
    REQUIRE(ec == std::errc());
    tokens.emplace_back(buffer, end);
  }
  while (tokens.size() % 3 != 0) tokens.emplace_back("1");
  std::string text =
      "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 3 Xposition Yposition Zposition\n}\nMOTION\nFrames: " +
      std::to_string(tokens.size() / 3) + "\nFrame Time: 0.01\n";
  for (std::size_t t = 0; t < tokens.size(); ++t) text += tokens[t] + (t % 3 == 2 ? "\n" : (t % 2 ? "\t" : " "));
  const Motion m = parse_bvh(text, "spellings.bvh");
  REQUIRE(m.channels.size() == static_cast<Eigen::Index>(tokens.size()));
  for (std::size_t t = 0; t < tokens.size(); ++t) {
    const std::string& token = tokens[t];
    const char* first = token.data() + (token[0] == '+' ? 1 : 0);
    double expected = 0.0;
    REQUIRE(std::from_chars(first, token.data() + token.size(), expected).ec == std::errc());
    const double got = m.channels.data()[t];
    INFO(token);
    CHECK(std::memcmp(&got, &expected, sizeof got) == 0);
  }
}

TEST_CASE("a token among short decimals is read as from_chars reads it, or named with its line", "[motion][bvh]") {
  // Frame lines of short decimals (-?D{1,7}.D{1,7}) take a fast path; any other token in such a line,
  // at its start, middle or end, must give the value or the error of the general path.
  const auto clip = [](const std::string& token, int column) {
    std::string text =
        "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation "
        "Xrotation\n}\nMOTION\nFrames: 5\nFrame Time: 0.01\n";  // frame f is on line 10 + f
    for (int f = 0; f < 5; ++f) {
      for (int c = 0; c < 6; ++c)
        text += (f == 2 && c == column ? token : std::to_string(c - 3) + ".12345" + std::to_string(f)) + (c < 5 ? " " : "\n");
    }
    return text;
  };
  const char* valid[] = {"+1.5", "1.", "12345678.5", "1.12345678", "-0.000000", "7", "-7", ".5", "1e3", "1234567.1234567"};
  for (const char* token : valid)
    for (int column : {0, 2, 5}) {
      INFO(token << " in column " << column);
      const Motion m = parse_bvh(clip(token, column), "valid.bvh");
      const char* first = token + (token[0] == '+' ? 1 : 0);
      double expected = 0.0;
      REQUIRE(std::from_chars(first, token + std::strlen(token), expected).ec == std::errc());
      if (column >= 3) expected = cadence::degrees_to_radians(1.0) * expected;
      const double got = m.channels(2, column);
      CHECK(std::memcmp(&got, &expected, sizeof got) == 0);
    }
  const char* bad[] = {"2.5x", "1..5", "--1.5", "-", "1.2.3", "x1.5", "1.5-"};
  for (const char* token : bad)
    for (int column : {0, 2, 5}) {
      INFO(token << " in column " << column);
      CHECK_THROWS_WITH(parse_bvh(clip(token, column), "bad.bvh"),
                        Contains(std::string("bad.bvh:12: expected a number, found '") + token + "'"));
    }
}

TEST_CASE("a tab after Frames: is accepted", "[motion][bvh]") {
  std::string text = slurp(fixture("two_joint.bvh"));
  text.replace(text.find("Frames: 3"), 9, "Frames:\t3");
  CHECK(parse_bvh(text, "tab.bvh").frame_count() == 3);
}

TEST_CASE("a value glued to Frames: or Frame Time: is read; a bad glued value names its line", "[motion][bvh]") {
  const std::string text = slurp(fixture("two_joint.bvh"));
  const Motion reference = parse_bvh(text, "two_joint.bvh");
  std::string glued = text;
  glued.replace(glued.find("Frames: 3"), 9, "Frames:3");
  const std::size_t time = glued.find("Frame Time: ");
  glued.replace(time, 12, "Frame Time:");
  const Motion m = parse_bvh(glued, "glued.bvh");
  CHECK(m.frame_count() == 3);
  CHECK(m.frame_time_s == reference.frame_time_s);
  CHECK(m.channels == reference.channels);
  std::string bad = text;
  bad.replace(bad.find("Frames: 3"), 9, "Frames:3x");
  CHECK_THROWS_WITH(parse_bvh(bad, "bad.bvh"), Catch::Contains("bad.bvh:") && Catch::Contains("'3x'"));
}

TEST_CASE("parse errors name file:line, what was expected and what was found", "[motion][bvh][errors]") {
  const std::pair<const char*, const char*> cases[] = {
      {"bad_truncated.bvh", "bad_truncated.bvh:9: expected '}' closing joint 'Chest' (opened on line 6), found end of file"},
      {"bad_few_numbers.bvh", "bad_few_numbers.bvh:20: frame 2: expected 9 numbers, found 8"},
      {"bad_many_numbers.bvh", "bad_many_numbers.bvh:21: frame 3: expected 9 numbers, found 10"},
      {"bad_missing_frames.bvh", "bad_missing_frames.bvh:21: expected 4 frame lines (Frames: on line 17), found 3"},
      {"bad_extra_frames.bvh", "bad_extra_frames.bvh:22: expected end of file after 3 frames"},
      {"bad_non_number.bvh", "bad_non_number.bvh:20: expected a number, found 'abc'"},
      {"bad_nan.bvh", "bad_nan.bvh:19: expected a finite number, found 'nan'"},
      {"bad_inf.bvh", "bad_inf.bvh:21: expected a finite number, found '-inf'"},
      {"bad_frame_time.bvh", "bad_frame_time.bvh:18: expected Frame Time > 0, found 0"},
      {"bad_negative_frame_time.bvh", "bad_negative_frame_time.bvh:18: expected Frame Time > 0, found -0.01"},
      {"bad_unbalanced_close.bvh", "bad_unbalanced_close.bvh:16: expected MOTION, found '}'"},
      {"bad_unbalanced_open.bvh",
       "bad_unbalanced_open.bvh:15: expected '}' closing joint 'Hips' (opened on line 2), found MOTION"},
      {"bad_channel.bvh", "bad_channel.bvh:9: expected a channel name"},
      {"bad_channel_count.bvh", "bad_channel_count.bvh:9: CHANNELS declares 4 channels, found 3 channel names"},
      {"bad_duplicate.bvh", "bad_duplicate.bvh:6: duplicate joint name 'Hips' (first defined on line 2)"},
      {"bad_brace_in_name.bvh", "bad_brace_in_name.bvh:2: expected a joint name without braces after ROOT, found 'Base{'"},
      {"bad_offset.bvh", "bad_offset.bvh:8: expected an OFFSET number, found 'x'"},
      {"bad_frames_count.bvh", "bad_frames_count.bvh:17: expected a frame count after Frames: (a non-negative integer), found 'many'"},
      {"bad_keyword.bvh", "bad_keyword.bvh:10: expected Site after End, found 'Sight'"},
  };
  for (const auto& [file, message] : cases) {
    INFO(file);
    REQUIRE_THROWS_AS(read_bvh(fixture(file)), cadence::ParseError);
    REQUIRE_THROWS_WITH(read_bvh(fixture(file)), Contains(message));
  }
}

TEST_CASE("the unknown channel error quotes the bad name", "[motion][bvh][errors]") {
  REQUIRE_THROWS_WITH(read_bvh(fixture("bad_channel.bvh")), Contains("found 'Yrot'"));
}

TEST_CASE("ParseError carries the path and line", "[motion][bvh][errors]") {
  try {
    read_bvh(fixture("bad_few_numbers.bvh"));
    FAIL("no exception");
  } catch (const cadence::ParseError& e) {
    CHECK(e.line() == 20);
    CHECK_THAT(e.path(), Contains("bad_few_numbers.bvh"));
  }
}

TEST_CASE("a missing file is an IoError naming it", "[motion][bvh][errors]") {
  REQUIRE_THROWS_AS(read_bvh(fixture("no_such_file.bvh")), cadence::IoError);
  REQUIRE_THROWS_WITH(read_bvh(fixture("no_such_file.bvh")), Contains("no_such_file.bvh"));
}

TEST_CASE("a huge declared Frames: fails on the missing lines without a huge allocation", "[motion][bvh][errors]") {
  std::string text = slurp(fixture("two_joint.bvh"));
  text.replace(text.find("Frames: 3"), 9, "Frames: 9000000000000000000");
  REQUIRE_THROWS_WITH(parse_bvh(text, "huge.bvh"), Contains("huge.bvh:21: expected 9000000000000000000 frame lines"));
}

TEST_CASE("empty and garbage inputs are parse errors", "[motion][bvh][errors]") {
  REQUIRE_THROWS_WITH(parse_bvh("", "empty.bvh"), Contains("empty.bvh:1: expected HIERARCHY, found end of file"));
  REQUIRE_THROWS_WITH(parse_bvh("HIERARCHY\nJOINT x\n", "g.bvh"), Contains("g.bvh:2: expected ROOT, found 'JOINT'"));
  REQUIRE_THROWS_WITH(parse_bvh("HIERARCHY\nROOT\n{\n", "n.bvh"), Contains("n.bvh:2: expected a joint name"));
}

TEST_CASE("a very deep hierarchy parses, runs FK and writes without recursion", "[motion][bvh]") {
  constexpr int kDepth = 100000;
  std::string text = "HIERARCHY\nROOT j0\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n";
  for (int i = 1; i < kDepth; ++i) text += "JOINT j" + std::to_string(i) + "\n{\nOFFSET 0 1 0\nCHANNELS 0\n";
  for (int i = 0; i < kDepth; ++i) text += "}\n";
  text += "MOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0\n";
  const Motion m = parse_bvh(text, "deep.bvh");
  REQUIRE(m.skeleton.joint_count() == kDepth);
  CHECK(m.skeleton.parents.back() == kDepth - 2);
  const PointMatrix p = forward_kinematics(m);
  CHECK(p(0, 3 * (kDepth - 1) + 1) == Approx(kDepth - 1));
  CHECK(guess_up_axis(m.skeleton) == Axis::Y);  // a chain along Y: no torso/legs split, tallest extent
  CHECK(guess_world_up_axis(m) == Axis::Y);
  const cadence::test::TempDir dir;
  write_bvh(m, dir / "deep.bvh");
  CHECK(read_bvh(dir / "deep.bvh").skeleton.joint_count() == kDepth);
}

TEST_CASE("write then read keeps hierarchy, names, orders, End Sites and values within 1e-6", "[motion][bvh]") {
  for (const char* name : {"two_joint.bvh", "quirks.bvh", "root3.bvh"}) {
    INFO(name);
    const Motion m = read_bvh(fixture(name));
    const cadence::test::TempDir dir;
    write_bvh(m, dir / "out.bvh");
    const Motion back = read_bvh(dir / "out.bvh");
    CHECK(back.skeleton.names == m.skeleton.names);
    CHECK(back.skeleton.parents == m.skeleton.parents);
    CHECK(back.skeleton.channels == m.skeleton.channels);
    REQUIRE(back.skeleton.end_sites.size() == m.skeleton.end_sites.size());
    for (std::size_t e = 0; e < m.skeleton.end_sites.size(); ++e) {
      CHECK(back.skeleton.end_sites[e].parent == m.skeleton.end_sites[e].parent);
      CHECK((back.skeleton.end_sites[e].offset - m.skeleton.end_sites[e].offset).norm() < 1e-6);
    }
    for (int j = 0; j < m.skeleton.joint_count(); ++j)
      CHECK((back.skeleton.offsets[static_cast<std::size_t>(j)] - m.skeleton.offsets[static_cast<std::size_t>(j)]).norm() < 1e-6);
    CHECK(back.frame_time_s == m.frame_time_s);
    REQUIRE(back.channels.rows() == m.channels.rows());
    REQUIRE(back.channels.cols() == m.channels.cols());
    CHECK((back.channels - m.channels).cwiseAbs().maxCoeff() < 1e-6);
  }
}

TEST_CASE("Frame Time is written with at least 7 significant digits, exactly", "[motion][bvh]") {
  Motion m = read_bvh(fixture("two_joint.bvh"));
  const cadence::test::TempDir dir;
  for (double frame_time : {0.008333, 0.0083333, 1.0 / 120.0, 0.0333333, 0.04, 2.5}) {
    m.frame_time_s = frame_time;
    write_bvh(m, dir / "t.bvh");
    const std::string text = slurp(dir / "t.bvh");
    const std::size_t at = text.find("Frame Time: ") + 12;
    const std::string written = text.substr(at, text.find('\n', at) - at);
    INFO(written);
    int digits = 0;
    bool leading = true;
    for (char c : written) {
      if (c < '0' || c > '9') continue;
      if (c != '0') leading = false;
      if (!leading) ++digits;
    }
    CHECK(digits >= 7);
    CHECK(read_bvh(dir / "t.bvh").frame_time_s == frame_time);
  }
}

TEST_CASE("write_bvh refuses to overwrite its source and leaves no temporary files", "[motion][bvh]") {
  const cadence::test::TempDir dir;
  const Motion m = read_bvh(fixture("two_joint.bvh"));
  write_bvh(m, dir / "a.bvh");
  const std::string before = slurp(dir / "a.bvh");
  REQUIRE_THROWS_AS(write_bvh(m, dir / "a.bvh", dir / "a.bvh"), cadence::IoError);
  CHECK(slurp(dir / "a.bvh") == before);
  write_bvh(m, dir / "b.bvh", dir / "a.bvh");
  int files = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator(dir.path)) ++files;
  CHECK(files == 2);
}

TEST_CASE("write_bvh rejects a motion whose channels do not fit the skeleton", "[motion][bvh]") {
  const cadence::test::TempDir dir;
  Motion m = read_bvh(fixture("two_joint.bvh"));
  m.channels.conservativeResize(m.channels.rows(), 5);
  REQUIRE_THROWS_WITH(write_bvh(m, dir / "x.bvh"), Contains("channels has 5 columns, the skeleton needs 9"));
  CHECK_FALSE(std::filesystem::exists(dir / "x.bvh"));
}

TEST_CASE("write_bvh into a missing directory is an IoError", "[motion][bvh]") {
  const cadence::test::TempDir dir;
  const Motion m = read_bvh(fixture("two_joint.bvh"));
  REQUIRE_THROWS_AS(write_bvh(m, dir / "missing" / "x.bvh"), cadence::IoError);
}
