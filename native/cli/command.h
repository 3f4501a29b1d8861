// The subcommands of the `dancelm` CLI, one file each (cmd_NAME.cpp defines NAME_command());
// main.cpp lists them. A command receives its own arguments (after the subcommand name) and
// returns the exit code. Bad input: throw dancelm::Error; main prints "dancelm NAME: message"
// and exits 2.
#pragma once
#include <string>
#include <vector>

namespace dancelm::cli {

struct Command {
  std::string name;
  std::string summary;  // one line, shown by `dancelm --help`
  std::string usage;    // full help text, shown by `dancelm NAME --help`
  int (*run)(const std::vector<std::string>& args);
};

Command beats_command();     // cmd_beats.cpp
Command convert_command();   // cmd_convert.cpp
Command generate_command();  // cmd_generate.cpp
Command info_command();      // cmd_info.cpp
Command score_command();     // cmd_score.cpp
Command tokenize_command();  // cmd_tokenize.cpp

}  // namespace dancelm::cli
