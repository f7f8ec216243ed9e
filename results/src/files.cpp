#include "results/files.hpp"
#include "common/read_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <ctime>
#include <fstream>
#include <regex>
#include <sstream>
#include <stdexcept>

namespace results {
namespace fs = std::filesystem;

namespace {

std::atomic<unsigned long> g_temp_counter{0};
std::atomic<unsigned long> g_run_counter{0};

[[noreturn]] void fail(const fs::path& path, const std::string& what, int err) {
  throw std::runtime_error("write_file_atomically: " + path.string() + ": " + what + ": " +
                           std::strerror(err));
}

std::string utc_format(const char* format) {
  const std::time_t now = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, format, &tm);
  return buf;
}

}  // namespace

void write_file_atomically(const fs::path& path, std::string_view content) {
  if (path.filename().empty()) fail(path, "not a file path", EINVAL);
  const fs::path dir = path.has_parent_path() ? path.parent_path() : fs::path(".");
  const fs::path temp =
      dir / ("." + path.filename().string() + ".tmp-" + std::to_string(::getpid()) + "-" +
             std::to_string(g_temp_counter.fetch_add(1)));
  const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
  if (fd < 0) fail(path, "cannot create temporary file " + temp.string(), errno);
  auto abort_with = [&](const std::string& what, int err) {
    ::close(fd);
    ::unlink(temp.c_str());
    fail(path, what, err);
  };
  const char* p = content.data();
  size_t left = content.size();
  while (left > 0) {
    const ssize_t n = ::write(fd, p, left);
    if (n < 0) {
      if (errno == EINTR) continue;
      abort_with("write failed", errno);
    }
    p += n;
    left -= static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0) abort_with("fsync failed", errno);
  if (::close(fd) != 0) {
    const int err = errno;
    ::unlink(temp.c_str());
    fail(path, "close failed", err);
  }
  if (::rename(temp.c_str(), path.c_str()) != 0) {
    const int err = errno;
    ::unlink(temp.c_str());
    fail(path, "rename failed", err);
  }
  // Make the rename itself durable.
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

std::string read_file(const fs::path& path) {
  std::string why;
  std::optional<std::string> text = common::read_bounded_file(path.string(), &why);
  if (!text) throw std::runtime_error(path.string() + ": " + why);
  return std::move(*text);
}

bool is_valid_folder_name(const std::string& name) {
  static const std::regex pattern("^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$");
  return std::regex_match(name, pattern);
}

fs::path make_run_folder(const fs::path& runs_dir, const std::string& job_name,
                         const std::string& run_id) {
  const std::string rule = ": must match ^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$ (one folder name)";
  if (!is_valid_folder_name(job_name))
    throw std::invalid_argument("job_name '" + job_name + "'" + rule);
  if (!is_valid_folder_name(run_id)) throw std::invalid_argument("run_id '" + run_id + "'" + rule);
  std::error_code ec;
  fs::create_directories(runs_dir, ec);
  if (ec) throw std::runtime_error(runs_dir.string() + ": cannot create folder: " + ec.message());
  const fs::path root = fs::weakly_canonical(fs::absolute(runs_dir));
  const fs::path folder = fs::weakly_canonical(root / job_name / run_id);
  // The pattern already excludes separators and "..", but a symlink inside runs_dir could
  // still point elsewhere: compare the resolved paths.
  const auto rel = folder.lexically_relative(root);
  if (rel.empty() || *rel.begin() == ".." || rel.is_absolute())
    throw std::invalid_argument("run folder " + folder.string() + " leaves runs_dir " +
                                root.string());
  fs::create_directories(folder, ec);
  if (ec) throw std::runtime_error(folder.string() + ": cannot create folder: " + ec.message());
  return folder;
}

std::string default_run_id() {
  return utc_format("%Y%m%dT%H%M%SZ") + "-" + std::to_string(::getpid()) + "-" +
         std::to_string(g_run_counter.fetch_add(1));
}

std::string utc_now_iso8601() {
  return utc_format("%Y-%m-%dT%H:%M:%SZ");
}

}  // namespace results
