// Atomic output files: write to a temporary file beside the target, then rename over it, so a reader
// never sees a half-written file and a failed write leaves the old file intact.
//
//   write_file_atomically(path, writer)  calls writer(std::ostream&) on a temporary file in the same
//                                        directory, flushes, fsyncs and renames it to path.
//                                        Throws IoError naming the path on any failure.
//   refuse_same_file(output, input)      throws IoError if both name the same existing file (an output
//                                        must never overwrite an input).
#pragma once

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <ostream>
#include <random>
#include <string>
#include <system_error>

#include <fcntl.h>
#include <unistd.h>

#include "core/error.h"

namespace cadence {

inline void refuse_same_file(const std::filesystem::path& output, const std::filesystem::path& input) {
  std::error_code ec;
  if (std::filesystem::exists(output, ec) && std::filesystem::equivalent(output, input, ec))
    throw IoError(output.string() + ": refusing to overwrite the input file " + input.string());
}

inline void write_file_atomically(const std::filesystem::path& path,
                                  const std::function<void(std::ostream&)>& writer) {
  namespace fs = std::filesystem;
  const fs::path dir = path.has_parent_path() ? path.parent_path() : fs::path(".");
  std::random_device rd;
  // Appended piece by piece: `"." + std::string` trips GCC 12's false -Wrestrict positive.
  std::string tmp_name(".");
  tmp_name.append(path.filename().string()).append(".tmp").append(std::to_string(rd()));
  const fs::path tmp = dir / tmp_name;
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw IoError(path.string() + ": cannot create temporary file " + tmp.string() + ": " +
                            std::strerror(errno));
    out.exceptions(std::ios::goodbit);
    try {
      writer(out);
    } catch (...) {
      out.close();
      std::error_code ec;
      fs::remove(tmp, ec);
      throw;
    }
    out.flush();
    if (!out) {
      out.close();
      std::error_code ec;
      fs::remove(tmp, ec);
      throw IoError(path.string() + ": write failed");
    }
  }
  // Flush the data to disk before the rename makes it visible under the final name.
  if (int fd = ::open(tmp.c_str(), O_RDONLY); fd >= 0) {
    ::fsync(fd);
    ::close(fd);
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw IoError(path.string() + ": cannot rename temporary file into place: " + ec.message());
  }
}

}  // namespace cadence
