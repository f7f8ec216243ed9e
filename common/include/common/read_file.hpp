// Reading an input file whole, with a size limit: a job, a gain file, a record or a checkpoint
// is at most kMaxInputFileBytes, so that a wrong path (/dev/zero, a disk image) gives a clear
// error instead of exhausting memory. Pipes and process substitutions are read like files.
// Thread safety: pure function of the file system.
#pragma once

#include <cstddef>
#include <fstream>
#include <optional>
#include <string>

namespace common {

/// 64 MiB: far above any job, gain file or record the tuner writes (a result.json of 400 runs
/// is about 1 MB), far below the machine's memory.
inline constexpr std::size_t kMaxInputFileBytes = std::size_t{64} << 20;

/// The content of `path`, or nullopt with *why set ("cannot open the file (...)", "the file is
/// larger than the input limit of 64 MiB", "the file could not be read"). Reads at most
/// max_bytes + 1 bytes.
inline std::optional<std::string> read_bounded_file(const std::string& path, std::string* why,
                                                    std::size_t max_bytes = kMaxInputFileBytes) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    *why = "cannot open the file (does it exist and is it readable?)";
    return std::nullopt;
  }
  std::string out;
  char buf[1 << 16];
  while (in) {
    in.read(buf, sizeof buf);
    out.append(buf, static_cast<std::size_t>(in.gcount()));
    if (out.size() > max_bytes) {
      *why =
          "the file is larger than the input limit of " + std::to_string(max_bytes >> 20) + " MiB";
      return std::nullopt;
    }
  }
  if (in.bad()) {
    *why = "the file could not be read";
    return std::nullopt;
  }
  return out;
}

}  // namespace common
