// Checks that an output can be written, made before the work that produces it, so that a
// long run does not end with "cannot open ... for writing" (the writers of the CLI use it;
// the Python writers use the same rules in addon/dancelm/core/output_paths.py). One rule per
// kind of output:
//   a file     its name is not a folder, and its folder exists and takes a new file: a
//              uniquely named file is created there exclusively, and removed.
// (A run folder, the third kind, has only Python writers: output_paths.py.) The error names the
// path and what is wrong with it.
// And the one temporary name a file is written under before it is renamed onto its final
// name (temporary_name; the rule and why it repeats the extension: output_paths.py).
#pragma once
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <string>

#include "base/error.h"

namespace dancelm {

namespace output_path_detail {

inline std::string folder_of(const std::string& path) {
  const auto slash = path.rfind('/');
  if (slash == std::string::npos) return ".";
  return slash == 0 ? "/" : path.substr(0, slash);
}

inline bool is_folder(const std::string& path) {
  struct stat st;
  return ::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

}  // namespace output_path_detail

// Throws dancelm::Error naming `path` unless a file can be written there.
inline void check_output_file(const std::string& path) {
  using namespace output_path_detail;
  if (path.empty()) throw Error("output file: the name is empty");
  if (path.back() == '/' || is_folder(path))
    throw Error("cannot write '" + path + "': it is a folder, not a file name");
  const std::string folder = folder_of(path);
  struct stat st;
  if (::stat(folder.c_str(), &st) != 0)
    throw Error("cannot write '" + path + "': the folder '" + folder + "' does not exist");
  if (!S_ISDIR(st.st_mode))
    throw Error("cannot write '" + path + "': '" + folder + "' is not a folder");
  // Writable for this process (ACLs, read-only mounts and root included): try it.
  static std::atomic<unsigned> counter{0};
  const std::string probe = folder + "/.dancelm-write-check-" + std::to_string(::getpid()) + "-" +
                            std::to_string(counter++);
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_EXCL, 0600);
  if (fd < 0)
    throw Error("cannot write '" + path + "': the folder '" + folder +
                "' does not take new files (" + std::strerror(errno) + ")");
  ::close(fd);
  ::unlink(probe.c_str());
}

// The name `path` is written under before it is renamed onto `path`: <path>.part<extension>,
// the extension as Python's os.path.splitext finds it (the last dot of the file name, leading
// dots not counted), so the two sides name a temporary file alike.
inline std::string temporary_name(const std::string& path) {
  const auto slash = path.rfind('/');
  size_t name = slash == std::string::npos ? 0 : slash + 1;
  while (name < path.size() && path[name] == '.') ++name;
  const auto dot = path.rfind('.');
  const bool has_extension = dot != std::string::npos && dot > name;
  return path + ".part" + (has_extension ? path.substr(dot) : std::string());
}

}  // namespace dancelm
