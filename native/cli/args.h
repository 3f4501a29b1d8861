// A small parser for `--name value`, `--flag` and positional arguments, shared by the
// subcommands. Unknown options and missing values are dancelm::Error (exit code 2).
#pragma once
#include <map>
#include <set>
#include <string>
#include <vector>

namespace dancelm::cli {

class Args {
 public:
  // `options` take a value, `flags` do not; anything else starting with "--" is an error.
  Args(const std::vector<std::string>& argv, const std::set<std::string>& options,
       const std::set<std::string>& flags);

  bool help() const { return help_; }
  bool flag(const std::string& name) const { return flags_.count(name) > 0; }
  bool has(const std::string& name) const { return values_.count(name) > 0; }
  std::string get(const std::string& name, const std::string& fallback = "") const;
  double get_double(const std::string& name, double fallback) const;
  long get_int(const std::string& name, long fallback) const;
  const std::vector<std::string>& positional() const { return positional_; }
  // Throws unless there are exactly `count` positional arguments, naming them.
  void expect_positional(size_t count, const std::string& names) const;

 private:
  bool help_ = false;
  std::set<std::string> flags_;
  std::map<std::string, std::string> values_;
  std::vector<std::string> positional_;
};

std::vector<std::string> split_list(const std::string& text, char separator = ',');

}  // namespace dancelm::cli
