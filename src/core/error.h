// The one error model of Cadence: every library reports bad input by throwing one of these.
//
//   Error           base class; what() is the whole message the CLI prints after "error: ".
//   ParseError      bad text in a file: carries the path and the 1-based line (and column, 0 = unknown);
//                   what() reads "walk.bvh:42: CHANNELS expects 3 or 6 values, got 4".
//   ParameterError  an option value out of range: "tempo: hop_length=0 must be > 0".
//   IoError         a file that cannot be opened, read, decoded or written: "song.wav: truncated".
//
// Normal outcomes (silence, no beats) are not errors. Programmer errors use assert().
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>

namespace cadence {

class Error : public std::runtime_error {
public:
  using std::runtime_error::runtime_error;
};

class ParseError : public Error {
public:
  ParseError(std::string path, std::size_t line, const std::string& message, std::size_t column = 0)
      : Error(format(path, line, column, message)), path_(std::move(path)), line_(line), column_(column) {}
  const std::string& path() const noexcept { return path_; }
  std::size_t line() const noexcept { return line_; }
  std::size_t column() const noexcept { return column_; }

private:
  static std::string format(const std::string& path, std::size_t line, std::size_t column,
                            const std::string& message) {
    // Appended piece by piece: GCC 12 reports a false -Wrestrict for `":" + std::to_string(n)` in
    // some inlining contexts.
    std::string out = path;
    if (line > 0) out.append(":").append(std::to_string(line));
    if (column > 0) out.append(":").append(std::to_string(column));
    return out.append(": ").append(message);
  }
  std::string path_;
  std::size_t line_ = 0;
  std::size_t column_ = 0;
};

class ParameterError : public Error {
public:
  using Error::Error;
};

class IoError : public Error {
public:
  using Error::Error;
};

}  // namespace cadence
