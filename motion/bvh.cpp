#include "motion/bvh.h"

#include <bit>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <sstream>
#include <string>
#include <unordered_map>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/units.h"

namespace cadence::motion {

namespace {

inline bool is_blank(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v'; }
inline bool is_space(char c) { return is_blank(c) || c == '\n'; }

// Quotes a token for an error message, shortened so a binary blob cannot flood the terminal.
std::string quote(std::string_view token) {
  constexpr std::size_t kMaxShown = 40;
  std::string out = "'";
  for (char c : token.substr(0, kMaxShown)) out += (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) ? '?' : c;
  if (token.size() > kMaxShown) out += "...";
  return out + "'";
}

inline bool is_digit(char c) { return static_cast<unsigned char>(c - '0') < 10; }

// SWAR digit helpers (one 64-bit word holds 8 characters, little-endian byte order only; the digit
// test and the conversion of Lemire's fast_float, parse_eight_digits_unrolled).

// How many of the word's leading bytes are decimal digits (0 to 8). A byte is a digit when its high
// nibble is 3 and adding 6 keeps it 3; a carry out of a byte only reaches bytes after the first
// non-digit, which do not count.
inline int leading_digits(std::uint64_t x) {
  constexpr std::uint64_t kHigh = 0xF0F0F0F0F0F0F0F0ull, kZeros = 0x3030303030303030ull;
  const std::uint64_t bad = ((x & kHigh) ^ kZeros) | (((x + 0x0606060606060606ull) & kHigh) ^ kZeros);
  return bad == 0 ? 8 : std::countr_zero(bad) / 8;
}

// The value of the word's first n digits, 1 <= n <= 8 (leading_digits(x) >= n). Subtracting '0'
// borrows only out of non-digit bytes, i.e. into discarded ones; the shift drops them and leaves
// leading zeros in front of the n digits.
inline std::uint64_t digits_value(std::uint64_t x, int n) {
  constexpr std::uint64_t kZeros = 0x3030303030303030ull;
  std::uint64_t v = (x - kZeros) << (8 * (8 - n));
  v = v * 10 + (v >> 8);
  return (((v & 0x000000FF000000FFull) * (100 + (1000000ull << 32))) +
          (((v >> 16) & 0x000000FF000000FFull) * (1 + (10000ull << 32)))) >> 32;
}

inline std::uint64_t load_word(const char* p) {
  std::uint64_t x = 0;
  std::memcpy(&x, p, 8);
  return x;
}

// The leading decimal digits (at most 8) of the 8 bytes at p: returns how many, their value in
// out_value.
inline int eight_digits(const char* p, std::uint64_t& out_value) {
  const std::uint64_t x = load_word(p);
  const int n = leading_digits(x);
  out_value = n == 0 ? 0 : digits_value(x, n);
  return n;
}

constexpr std::uint64_t kPowersOfTenInt[] = {1, 10, 100, 1000, 10000, 100000, 1000000, 10000000, 100000000};
constexpr double kPowersOfTen[] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9,  1e10, 1e11,
                                   1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

// -magnitude when negative, without a branch on the sign (magnitude >= 0, also +0: -0 then).
inline double with_sign(double magnitude, bool negative) {
  return std::bit_cast<double>(std::bit_cast<std::uint64_t>(magnitude) | (std::uint64_t{negative} << 63));
}

// Appends the run of digits at q to mantissa (mantissa * 10^count + value; wraps past 19 digits, which
// the caller rejects by count); returns its end.
inline const char* consume_digits(const char* q, const char* end, std::uint64_t& mantissa) {
  if constexpr (std::endian::native == std::endian::little) {
    while (end - q >= 8) {
      std::uint64_t value = 0;
      const int n = eight_digits(q, value);
      mantissa = mantissa * kPowersOfTenInt[n] + value;
      q += n;
      if (n < 8) return q;
    }
  }
  while (q < end && is_digit(*q)) {
    mantissa = 10 * mantissa + static_cast<unsigned>(*q - '0');
    ++q;
  }
  return q;
}

// Exact fast path for the numbers BVH exporters write: -?DIGITS(.DIGITS)? followed by whitespace or
// the end, with a mantissa m < 2^53 and at most 22 decimals. Then m and 10^decimals are both exact
// doubles and one IEEE division rounds m / 10^decimals correctly (Clinger 1990), so the value is
// bit-identical to std::from_chars. Returns the end of the number in out_value, or nullptr when the
// token is anything else (the caller then asks std::from_chars, which also reports the errors).
const char* read_plain_decimal(const char* p, const char* end, double& out_value) {
  constexpr int kMaxDigits = 19;  // 10^19 - 1 < 2^64: the mantissa cannot overflow
  constexpr std::uint64_t kMaxExact = std::uint64_t{1} << 53;
  const bool negative = p < end && *p == '-';
  if (negative) ++p;
  std::uint64_t mantissa = 0;
  const char* q = p;
  while (q < end && is_digit(*q)) {  // integer parts are short: a plain loop beats the 8-byte word
    mantissa = 10 * mantissa + static_cast<unsigned>(*q - '0');
    ++q;
  }
  int digits = static_cast<int>(q - p);
  if (digits == 0) return nullptr;
  int decimals = 0;
  if (q < end && *q == '.') {
    const char* fraction = ++q;
    q = consume_digits(q, end, mantissa);
    decimals = static_cast<int>(q - fraction);
    if (decimals == 0) return nullptr;
    digits += decimals;
  }
  if (digits > kMaxDigits || decimals > 22 || mantissa > kMaxExact) return nullptr;
  if (q < end && !is_space(*q)) return nullptr;
  out_value = with_sign(static_cast<double>(mantissa) / kPowersOfTen[decimals], negative);
  return q;
}

// Bytes read_short_decimal may read from its p: a sign, then two 8-byte words (the integer digits with
// the point, the fraction digits with the terminator): 17, and one to spare.
constexpr std::ptrdiff_t kShortDecimalBytes = 18;

// The spelling nearly every exporter writes, -?D{1,7}.D{1,7} followed by whitespace: the same exact
// value as read_plain_decimal (at most 14 digits, so the mantissa is below 2^53, and at most 7
// decimals), with each part's digits converted as one 8-byte word. Requires end - p >=
// kShortDecimalBytes. Returns nullptr for anything else, which the caller hands to read_plain_decimal.
inline const char* read_short_decimal(const char* p, double& out_value) {
  const bool negative = *p == '-';
  p += negative;
  // Token boundaries by predicted branches (a column's digit counts repeat from frame to frame), the
  // digits' values by SWAR: the next token's position then does not wait on the arithmetic.
  int whole = 0;
  while (whole < 8 && is_digit(p[whole])) ++whole;
  if (whole == 0 || whole == 8 || p[whole] != '.') return nullptr;
  const char* fraction = p + whole + 1;
  int decimals = 0;
  while (decimals < 8 && is_digit(fraction[decimals])) ++decimals;
  if (decimals == 0 || decimals == 8) return nullptr;
  const char* stop = fraction + decimals;
  if (!is_space(*stop)) return nullptr;
  const std::uint64_t mantissa =
      digits_value(load_word(p), whole) * kPowersOfTenInt[decimals] + digits_value(load_word(fraction), decimals);
  out_value = with_sign(static_cast<double>(mantissa) / kPowersOfTen[decimals], negative);
  return stop;
}

// A cursor over the whole file buffer that knows its 1-based line number.
class Scanner {
public:
  Scanner(std::string_view text, const std::string& name) : text_(text), name_(name) {
    if (text_.substr(0, 3) == "\xEF\xBB\xBF") pos_ = 3;  // UTF-8 byte order mark
  }

  [[noreturn]] void fail(const std::string& message) const { throw ParseError(name_, line_, message); }
  [[noreturn]] void fail_at(std::size_t line, const std::string& message) const {
    throw ParseError(name_, line, message);
  }

  std::size_t line() const { return line_; }
  bool at_end() const { return pos_ >= text_.size(); }
  std::size_t remaining() const { return text_.size() - pos_; }

  void skip_space() {
    while (pos_ < text_.size() && is_space(text_[pos_])) {
      if (text_[pos_] == '\n') ++line_;
      ++pos_;
    }
  }
  void skip_blanks() {
    while (pos_ < text_.size() && is_blank(text_[pos_])) ++pos_;
  }

  // Next whitespace-separated token, crossing lines; '{' and '}' are tokens of their own. Empty at end.
  std::string_view next_token() {
    skip_space();
    return take_token();
  }
  // Next token on the current line only; empty at the end of the line.
  std::string_view next_token_on_line() {
    skip_blanks();
    return take_token();
  }
  // Remaining text of the current line, trimmed; the cursor stays before the newline.
  std::string_view rest_of_line() {
    skip_blanks();
    const std::size_t start = pos_;
    while (pos_ < text_.size() && text_[pos_] != '\n') ++pos_;
    std::size_t end = pos_;
    while (end > start && is_blank(text_[end - 1])) --end;
    return text_.substr(start, end - start);
  }
  void unread(std::string_view token) { pos_ = static_cast<std::size_t>(token.data() - text_.data()); }

  std::string_view expect_token(std::string_view what) {
    const std::string_view token = next_token();
    if (token.empty()) fail_at(last_line_, "expected " + std::string(what) + ", found end of file");
    return token;
  }
  // The line of the last token read: where an unexpected end of file is reported.
  std::size_t last_line() const { return last_line_; }
  void expect_keyword(std::string_view keyword) {
    const std::string_view token = expect_token(keyword);
    if (token != keyword) fail("expected " + std::string(keyword) + ", found " + quote(token));
  }

  double expect_number(std::string_view what) { return to_number(expect_token(what), what); }

  double to_number(std::string_view token, std::string_view what) const {
    const char* first = token.data();
    const char* last = first + token.size();
    if (first != last && *first == '+') ++first;
    double value = 0.0;
    const auto [end, ec] = std::from_chars(first, last, value);
    if (ec == std::errc::result_out_of_range)
      fail("expected " + std::string(what) + ", found out-of-range number " + quote(token));
    if (ec != std::errc() || end != last) fail("expected " + std::string(what) + ", found " + quote(token));
    if (!std::isfinite(value)) fail("expected a finite " + std::string(what) + ", found " + quote(token));
    return value;
  }

  long expect_count(std::string_view what) { return to_count(expect_token(what), what); }

  long to_count(std::string_view token, std::string_view what) const {
    long value = 0;
    const auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), value);
    if (ec != std::errc() || end != token.data() + token.size() || value < 0)
      fail("expected " + std::string(what) + " (a non-negative integer), found " + quote(token));
    return value;
  }

  // Frame lines: parse the numbers of one line into out (at most `expected`), returning how many the
  // line holds. Advances past the newline. Hot loop of the reader: short decimals take the exact fast
  // path of read_short_decimal, other plain decimals that of read_plain_decimal; anything else
  // (exponents, long mantissas, bad tokens) goes to from_chars.
  std::size_t read_frame_line(double* out, std::size_t expected, const double* scale) {
    std::size_t count = 0;
    last_line_ = line_;
    const char* p = text_.data() + pos_;
    const char* end = text_.data() + text_.size();
    while (true) {
      // The common layout, short decimals each followed by one space, runs without the general token
      // handling below; anything else (other blanks, '+', other spellings, the end of the line, the
      // file's last bytes) goes there from the token's start.
      if constexpr (std::endian::native == std::endian::little) {
        while (count < expected && end - p >= kShortDecimalBytes) {
          double value = 0.0;
          const char* stop = read_short_decimal(p, value);
          if (stop == nullptr) break;
          out[count] = value * scale[count];
          ++count;
          p = stop;
          if (*p != ' ') break;
          ++p;
        }
      }
      while (p < end && is_blank(*p)) ++p;
      if (p >= end || *p == '\n') break;
      const char* token_start = p;
      const char* first = (*p == '+') ? p + 1 : p;
      double value = 0.0;
      const char* stop = std::endian::native == std::endian::little && end - first >= kShortDecimalBytes
                             ? read_short_decimal(first, value)
                             : nullptr;
      if (stop == nullptr) stop = read_plain_decimal(first, end, value);
      if (stop == nullptr) {
        const auto [from_chars_stop, ec] = std::from_chars(first, end, value);
        stop = from_chars_stop;
        if (ec != std::errc() || (stop < end && !is_space(*stop)) || !std::isfinite(value)) {
          const char* token_end = token_start;
          while (token_end < end && !is_space(*token_end)) ++token_end;
          pos_ = static_cast<std::size_t>(token_start - text_.data());
          const std::string_view token(token_start, static_cast<std::size_t>(token_end - token_start));
          if (ec == std::errc() && !std::isfinite(value)) fail("expected a finite number, found " + quote(token));
          if (ec == std::errc::result_out_of_range) fail("expected a number, found out-of-range " + quote(token));
          fail("expected a number, found " + quote(token));
        }
      }
      if (count < expected) out[count] = value * scale[count];
      ++count;
      p = stop;
    }
    pos_ = static_cast<std::size_t>(p - text_.data());
    if (pos_ < text_.size()) {  // the newline
      ++pos_;
      ++line_;
    }
    return count;
  }

  // True when the rest of the current line is blank; then consumes it and its newline.
  bool skip_blank_line() {
    std::size_t p = pos_;
    while (p < text_.size() && is_blank(text_[p])) ++p;
    if (p < text_.size() && text_[p] != '\n') return false;
    pos_ = p;
    if (pos_ < text_.size()) {
      ++pos_;
      ++line_;
    }
    return true;
  }

private:
  std::string_view take_token() {
    const std::size_t start = pos_;
    if (pos_ < text_.size()) last_line_ = line_;
    if (pos_ < text_.size() && (text_[pos_] == '{' || text_[pos_] == '}')) {
      ++pos_;
    } else {
      while (pos_ < text_.size() && !is_space(text_[pos_]) && text_[pos_] != '{' && text_[pos_] != '}') ++pos_;
    }
    return text_.substr(start, pos_ - start);
  }

  std::string_view text_;
  const std::string& name_;
  std::size_t pos_ = 0;
  std::size_t line_ = 1;
  std::size_t last_line_ = 1;
};

struct OpenJoint {
  int joint = -1;
  std::size_t line = 0;  // where its '{' was
  bool has_offset = false;
  bool has_channels = false;
};

void parse_end_site(Scanner& in, Skeleton& skeleton, int parent) {
  const std::string_view site = in.expect_token("Site after End");
  if (site != "Site" && site != "site") in.fail("expected Site after End, found " + quote(site));
  in.expect_keyword("{");
  in.expect_keyword("OFFSET");
  EndSite end_site;
  end_site.parent = parent;
  for (int a = 0; a < 3; ++a) end_site.offset[a] = in.expect_number("an OFFSET number");
  const std::string_view close = in.expect_token("'}' closing the End Site");
  if (close != "}") in.fail("expected '}' closing the End Site, found " + quote(close));
  skeleton.end_sites.push_back(end_site);
}

void parse_channels(Scanner& in, Skeleton& skeleton, int joint) {
  const long declared = in.expect_count("a channel count after CHANNELS");
  if (declared > 6) in.fail("CHANNELS expects 0 to 6 channels, got " + std::to_string(declared));
  auto& channels = skeleton.channels[static_cast<std::size_t>(joint)];
  bool seen[6] = {false, false, false, false, false, false};
  for (long c = 0; c < declared; ++c) {
    const std::string_view token = in.next_token_on_line();
    if (token.empty())
      in.fail("CHANNELS declares " + std::to_string(declared) + " channels, found " + std::to_string(c) +
              " channel names");
    ChannelType type{};
    if (!parse_channel_type(std::string(token), type))
      in.fail("expected a channel name (Xposition, Yposition, Zposition, Xrotation, Yrotation, Zrotation), found " +
              quote(token));
    if (seen[static_cast<int>(type)]) in.fail("channel " + quote(token) + " listed twice for one joint");
    seen[static_cast<int>(type)] = true;
    channels.push_back(type);
  }
  const std::string_view extra = in.next_token_on_line();
  if (!extra.empty())
    in.fail("CHANNELS declares " + std::to_string(declared) + " channels, found more names: " + quote(extra));
}

// Iterative (explicit stack), so a very deep hierarchy cannot overflow the call stack.
Skeleton parse_hierarchy(Scanner& in) {
  Skeleton skeleton;
  std::unordered_map<std::string, std::size_t> name_lines;
  std::vector<OpenJoint> open;

  in.expect_keyword("HIERARCHY");
  in.expect_keyword("ROOT");
  auto begin_joint = [&](std::string_view keyword, int parent) {
    const std::size_t line = in.line();
    std::string_view name = in.rest_of_line();
    bool brace_on_line = false;
    if (!name.empty() && name.back() == '{') {
      brace_on_line = true;
      name.remove_suffix(1);
      while (!name.empty() && is_blank(name.back())) name.remove_suffix(1);
    }
    if (name.empty()) in.fail("expected a joint name after " + std::string(keyword) + ", found end of line");
    // A brace inside a name could not be written back unambiguously (found by fuzz_bvh).
    if (name.find_first_of("{}") != std::string_view::npos)
      in.fail("expected a joint name without braces after " + std::string(keyword) + ", found " + quote(name));
    std::string joint_name(name);
    if (const auto it = name_lines.find(joint_name); it != name_lines.end())
      in.fail("duplicate joint name " + quote(joint_name) + " (first defined on line " +
              std::to_string(it->second) + ")");
    name_lines.emplace(joint_name, line);
    skeleton.names.push_back(std::move(joint_name));
    skeleton.parents.push_back(parent);
    skeleton.offsets.push_back(Eigen::Vector3d::Zero());
    skeleton.channels.emplace_back();
    if (!brace_on_line) in.expect_keyword("{");
    open.push_back({skeleton.joint_count() - 1, line, false, false});
  };
  begin_joint("ROOT", -1);

  while (!open.empty()) {
    OpenJoint& current = open.back();
    const std::string_view token = in.next_token();
    const std::string& current_name = skeleton.names[static_cast<std::size_t>(current.joint)];
    if (token.empty())
      in.fail_at(in.last_line(), "expected '}' closing joint " + quote(current_name) + " (opened on line " +
                                     std::to_string(current.line) + "), found end of file");
    if (token == "MOTION")
      in.fail("expected '}' closing joint " + quote(current_name) + " (opened on line " +
              std::to_string(current.line) + "), found MOTION (unbalanced braces: more '{' than '}')");
    if (token == "OFFSET") {
      if (current.has_offset) in.fail("expected one OFFSET for joint " + quote(current_name) + ", found a second");
      current.has_offset = true;
      Eigen::Vector3d& offset = skeleton.offsets[static_cast<std::size_t>(current.joint)];
      for (int a = 0; a < 3; ++a) offset[a] = in.expect_number("an OFFSET number");
    } else if (token == "CHANNELS") {
      if (current.has_channels)
        in.fail("expected one CHANNELS for joint " + quote(current_name) + ", found a second");
      current.has_channels = true;
      parse_channels(in, skeleton, current.joint);
    } else if (token == "JOINT") {
      if (!current.has_offset) in.fail("expected OFFSET in joint " + quote(current_name) + ", found JOINT");
      begin_joint("JOINT", current.joint);
    } else if (token == "End") {
      if (!current.has_offset) in.fail("expected OFFSET in joint " + quote(current_name) + ", found End Site");
      parse_end_site(in, skeleton, current.joint);
    } else if (token == "}") {
      if (!current.has_offset) in.fail("expected OFFSET in joint " + quote(current_name) + ", found '}'");
      open.pop_back();
    } else {
      in.fail("expected OFFSET, CHANNELS, JOINT, End Site or '}' in joint " + quote(current_name) + ", found " +
              quote(token));
    }
  }
  index_channels(skeleton);
  return skeleton;
}

}  // namespace

Motion parse_bvh(std::string_view text, const std::string& name) {
  Scanner in(text, name);
  Motion motion;
  motion.skeleton = parse_hierarchy(in);

  const std::string_view after = in.expect_token("MOTION");
  if (after == "}") in.fail("expected MOTION, found '}' (unbalanced braces: more '}' than '{')");
  if (after == "ROOT") in.fail("expected MOTION, found a second ROOT (only one skeleton per file is supported)");
  if (after != "MOTION") in.fail("expected MOTION, found " + quote(after));

  // Some exporters glue the value to its key ("Frames:343", "Time:0.0083333"); both spellings are read.
  auto glued = [](std::string_view token, std::string_view key) {
    return token.size() > key.size() && token.substr(0, key.size()) == key;
  };
  const std::string_view frames_key = in.expect_token("Frames:");
  const bool frames_glued = glued(frames_key, "Frames:");
  if (frames_key != "Frames:" && !frames_glued) in.fail("expected Frames:, found " + quote(frames_key));
  const std::size_t frames_line = in.line();
  const long declared = frames_glued ? in.to_count(frames_key.substr(7), "a frame count after Frames:")
                                     : in.expect_count("a frame count after Frames:");

  in.expect_keyword("Frame");
  const std::string_view time_key = in.expect_token("Time:");
  const bool time_glued = glued(time_key, "Time:");
  if (time_key != "Time:" && !time_glued) in.fail("expected Time: after Frame, found " + quote(time_key));
  const double frame_time_s = time_glued ? in.to_number(time_key.substr(5), "a Frame Time in seconds")
                                         : in.expect_number("a Frame Time in seconds");
  if (!(frame_time_s > 0.0)) in.fail("expected Frame Time > 0, found " + std::to_string(frame_time_s));
  motion.frame_time_s = frame_time_s;
  const std::string_view trailing = in.next_token_on_line();
  if (!trailing.empty()) in.fail("expected end of line after Frame Time, found " + quote(trailing));
  in.skip_blank_line();

  const int channels = motion.skeleton.channel_count();
  if (channels == 0 && declared > 0) in.fail("expected at least one channel in the hierarchy, found none");
  // Each frame line holds `channels` numbers of at least one character plus a separator, so the file's
  // remaining bytes bound the frame count: a huge "Frames:" cannot make us allocate beyond them.
  const std::size_t max_frames = channels == 0 ? 0 : (in.remaining() + 1) / (2 * static_cast<std::size_t>(channels));
  const std::size_t rows = std::min(static_cast<std::size_t>(declared), max_frames);
  motion.channels.resize(static_cast<Eigen::Index>(rows), channels);

  std::vector<double> scale(static_cast<std::size_t>(channels), 1.0);
  for (std::size_t j = 0; j < motion.skeleton.channels.size(); ++j)
    for (std::size_t c = 0; c < motion.skeleton.channels[j].size(); ++c)
      if (is_rotation(motion.skeleton.channels[j][c]))
        scale[static_cast<std::size_t>(motion.skeleton.first_channel[j]) + c] = degrees_to_radians(1.0);

  const auto expected = static_cast<std::size_t>(channels);
  std::vector<double> overflow(expected);
  for (long f = 0; f < declared; ++f) {
    while (!in.at_end() && in.skip_blank_line()) {
    }
    if (in.at_end())
      in.fail_at(in.last_line(), "expected " + std::to_string(declared) + " frame lines (Frames: on line " + std::to_string(frames_line) +
              "), found " + std::to_string(f) + " before the end of file");
    // rows < declared only when the file is too short to hold `declared` frames: the frame past `rows`
    // is then certainly short or missing, so it is parsed into scratch only to report the error.
    const std::size_t line = in.line();
    double* out = static_cast<std::size_t>(f) < rows ? motion.channels.row(static_cast<Eigen::Index>(f)).data()
                                                     : overflow.data();
    const std::size_t found = in.read_frame_line(out, expected, scale.data());
    if (found != expected)
      in.fail_at(line, "frame " + std::to_string(f + 1) + ": expected " + std::to_string(expected) +
                           " numbers, found " + std::to_string(found));
  }
  while (!in.at_end() && in.skip_blank_line()) {
  }
  if (!in.at_end())
    in.fail("expected end of file after " + std::to_string(declared) + " frames (Frames: on line " +
            std::to_string(frames_line) + "), found more data: " + quote(in.rest_of_line()));
  return motion;
}

Motion read_bvh(const std::filesystem::path& path) {
  std::ifstream file(path, std::ios::binary);
  if (!file) throw IoError(path.string() + ": cannot open for reading: " + std::strerror(errno));
  std::string text;
  file.seekg(0, std::ios::end);
  const std::streamoff size = file.tellg();
  if (size < 0) throw IoError(path.string() + ": cannot determine the file size");
  file.seekg(0, std::ios::beg);
  text.resize(static_cast<std::size_t>(size));
  file.read(text.data(), size);
  if (file.gcount() != size) throw IoError(path.string() + ": read failed");
  return parse_bvh(text, path.string());
}

namespace {

void append_number(std::string& out, double value) {
  char buffer[64];
  const auto [end, ec] = std::to_chars(buffer, buffer + sizeof buffer, value, std::chars_format::fixed, 6);
  if (ec != std::errc()) {
    const auto [end2, ec2] = std::to_chars(buffer, buffer + sizeof buffer, value);
    (void)ec2;
    out.append(buffer, end2);
    return;
  }
  // "-0.000000" reads back as 0 but looks odd; drop the sign.
  if (end - buffer == 9 && std::memcmp(buffer, "-0.000000", 9) == 0) {
    out.append("0.000000");
    return;
  }
  out.append(buffer, end);
}

// Frame Time with at least 7 significant digits, and the exact double as read: the shortest round-trip
// form when it already has >= 7 digits, otherwise that same decimal value padded with zeros.
std::string format_frame_time(double frame_time_s) {
  char buffer[64];
  const std::to_chars_result shortest =
      std::to_chars(buffer, buffer + sizeof buffer, frame_time_s, std::chars_format::scientific);
  std::string scientific(buffer, shortest.ptr);
  const std::size_t e = scientific.find('e');
  int digits = 0;
  for (std::size_t i = 0; i < e; ++i) digits += (scientific[i] >= '0' && scientific[i] <= '9');
  const int exponent = std::stoi(scientific.substr(e + 1));
  constexpr int kMinDigits = 7;
  const int precision = std::max(0, std::max(kMinDigits, digits) - 1 - exponent);
  const std::to_chars_result fixed =
      std::to_chars(buffer, buffer + sizeof buffer, frame_time_s, std::chars_format::fixed, precision);
  if (fixed.ec != std::errc()) return scientific;
  return std::string(buffer, fixed.ptr);
}

std::string format_validated(const Motion& motion) {
  const Skeleton& skeleton = motion.skeleton;
  const int joints = skeleton.joint_count();
  std::vector<std::vector<int>> children(static_cast<std::size_t>(joints));
  std::vector<std::vector<int>> sites(static_cast<std::size_t>(joints));
  for (int j = 1; j < joints; ++j) children[static_cast<std::size_t>(skeleton.parents[static_cast<std::size_t>(j)])].push_back(j);
  for (std::size_t e = 0; e < skeleton.end_sites.size(); ++e)
    sites[static_cast<std::size_t>(skeleton.end_sites[e].parent)].push_back(static_cast<int>(e));

  std::string out;
  out.reserve(static_cast<std::size_t>(motion.channels.size()) * 11 + static_cast<std::size_t>(joints) * 96 + 256);
  out += "HIERARCHY\n";
  // Indentation is capped so that a very deep hierarchy stays linear in size (BVH ignores whitespace).
  constexpr std::size_t kMaxIndent = 64;
  auto indent = [&](std::size_t depth) { out.append(std::min(depth, kMaxIndent), '\t'); };
  auto offset_line = [&](std::size_t depth, const Eigen::Vector3d& offset) {
    indent(depth);
    out += "OFFSET";
    for (int a = 0; a < 3; ++a) {
      out += ' ';
      append_number(out, offset[a]);
    }
    out += '\n';
  };

  // Explicit stack of (joint, next child index) so deep hierarchies do not recurse.
  struct Frame {
    int joint;
    std::size_t next_child;
  };
  std::vector<Frame> stack;
  auto open_joint = [&](int j) {
    const std::size_t depth = stack.size();
    const auto uj = static_cast<std::size_t>(j);
    indent(depth);
    out += (j == 0 ? "ROOT " : "JOINT ");
    out += skeleton.names[uj];
    out += '\n';
    indent(depth);
    out += "{\n";
    offset_line(depth + 1, skeleton.offsets[uj]);
    indent(depth + 1);
    out += "CHANNELS ";
    out += std::to_string(skeleton.channels[uj].size());
    for (ChannelType t : skeleton.channels[uj]) {
      out += ' ';
      out += channel_name(t);
    }
    out += '\n';
    stack.push_back({j, 0});
  };
  if (joints > 0) open_joint(0);
  while (!stack.empty()) {
    Frame& top = stack.back();
    const auto uj = static_cast<std::size_t>(top.joint);
    if (top.next_child < children[uj].size()) {
      const int child = children[uj][top.next_child++];
      open_joint(child);
      continue;
    }
    const std::size_t depth = stack.size();
    for (int e : sites[uj]) {
      indent(depth);
      out += "End Site\n";
      indent(depth);
      out += "{\n";
      offset_line(depth + 1, skeleton.end_sites[static_cast<std::size_t>(e)].offset);
      indent(depth);
      out += "}\n";
    }
    stack.pop_back();
    indent(depth - 1);
    out += "}\n";
  }

  out += "MOTION\nFrames: ";
  out += std::to_string(motion.frame_count());
  out += "\nFrame Time: ";
  out += format_frame_time(motion.frame_time_s);
  out += '\n';

  const int columns = static_cast<int>(motion.channels.cols());
  std::vector<double> scale(static_cast<std::size_t>(columns), 1.0);
  for (int j = 0; j < joints; ++j)
    for (std::size_t c = 0; c < skeleton.channels[static_cast<std::size_t>(j)].size(); ++c)
      if (is_rotation(skeleton.channels[static_cast<std::size_t>(j)][c]))
        scale[static_cast<std::size_t>(skeleton.first_channel[static_cast<std::size_t>(j)]) + c] = radians_to_degrees(1.0);
  for (int f = 0; f < motion.frame_count(); ++f) {
    const double* row = motion.channels.row(f).data();
    for (int c = 0; c < columns; ++c) {
      if (c > 0) out += ' ';
      append_number(out, row[c] * scale[static_cast<std::size_t>(c)]);
    }
    out += '\n';
  }
  return out;
}

void validate_for_writing(const Motion& motion, const std::string& where) {
  const Skeleton& skeleton = motion.skeleton;
  const int joints = skeleton.joint_count();
  if (joints == 0) throw ParameterError(where + "the skeleton has no joints");
  const auto n = static_cast<std::size_t>(joints);
  if (skeleton.parents.size() != n || skeleton.offsets.size() != n || skeleton.channels.size() != n ||
      skeleton.first_channel.size() != n)
    throw ParameterError(where + "skeleton fields names/parents/offsets/channels/first_channel differ in size");
  for (int j = 0; j < joints; ++j) {
    const int p = skeleton.parents[static_cast<std::size_t>(j)];
    if (j == 0 ? p != -1 : (p < 0 || p >= j))
      throw ParameterError(where + "parents[" + std::to_string(j) + "]=" + std::to_string(p) +
                           " breaks depth-first order (root -1, else 0 <= parent < joint)");
  }
  for (const EndSite& site : skeleton.end_sites)
    if (site.parent < 0 || site.parent >= joints)
      throw ParameterError(where + "End Site parent " + std::to_string(site.parent) + " is not a joint");
  if (motion.channels.cols() != skeleton.channel_count())
    throw ParameterError(where + "channels has " + std::to_string(motion.channels.cols()) +
                         " columns, the skeleton needs " + std::to_string(skeleton.channel_count()));
  if (!(motion.frame_time_s > 0.0) || !std::isfinite(motion.frame_time_s))
    throw ParameterError(where + "frame_time_s=" + std::to_string(motion.frame_time_s) + " must be > 0");
  if (!motion.channels.allFinite()) throw ParameterError(where + "channels hold NaN or Inf values");
}

}  // namespace

std::string format_bvh(const Motion& motion) {
  validate_for_writing(motion, "format_bvh: ");
  return format_validated(motion);
}

void write_bvh(const Motion& motion, const std::filesystem::path& path, const std::filesystem::path& source) {
  validate_for_writing(motion, path.string() + ": write_bvh: ");
  if (!source.empty()) refuse_same_file(path, source);
  const std::string text = format_validated(motion);
  write_file_atomically(path, [&](std::ostream& out) { out.write(text.data(), static_cast<std::streamsize>(text.size())); });
}

}  // namespace cadence::motion
