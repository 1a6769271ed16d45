// CheckedFile: a file an example writes (its log, plans, metadata), with every failure a
// ConfigError naming the file: the folder cannot be made, the file cannot be opened (a name too
// long), or a write was lost (a full disk), found as soon as the stream knows of it.
#pragma once

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <system_error>
#include <utility>

#include "config.hpp"

namespace amppi::examples {

/// A file the run writes, checked: open() creates the folder it is in and throws ConfigError
/// naming the file when it cannot be opened, finish() when a write failed (a full disk, a
/// name too long).
class CheckedFile {
 public:
  explicit CheckedFile(std::string path) : path_(std::move(path)) {
    const std::filesystem::path folder = std::filesystem::path(path_).parent_path();
    std::error_code error;
    if (!folder.empty()) std::filesystem::create_directories(folder, error);
    if (error) throw ConfigError(path_ + ": cannot create the folder: " + error.message());
    out_.open(path_);
    if (!out_) throw ConfigError(path_ + ": cannot write the file");
    out_.precision(9);
  }
  std::ofstream& stream() { return out_; }
  /// Throws ConfigError if a write failed so far (the stream's buffer could not be written
  /// out); cheap, so a run can check after every row instead of learning of a full disk at its
  /// end.
  void check() {
    if (!out_.good()) fail();
  }
  /// Writes out what is buffered and checks it arrived: before a run, with the header written,
  /// this finds an output that takes no data (a full disk, /dev/full) before the run's time is
  /// spent.
  void flush_and_check() {
    errno = 0;
    out_.flush();
    if (!out_.good()) fail();
  }
  /// Flushes and closes; throws ConfigError if anything written was lost.
  void finish() {
    errno = 0;
    out_.flush();
    const bool ok = out_.good();
    out_.close();
    if (!ok || out_.fail()) fail();
  }

 private:
  [[noreturn]] void fail() const {
    const int error = errno;
    throw ConfigError(path_ + ": writing the file failed (" +
                      (error != 0 ? std::string(std::strerror(error)) : "disk full?") + ")");
  }

  std::string path_;
  std::ofstream out_;
};

}  // namespace amppi::examples
