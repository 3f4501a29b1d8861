// Subcommands of the `dancelm` CLI register themselves here, so each lives in its own file.
// A command receives its own arguments (after the subcommand name) and returns the exit
// code. Bad input: throw dancelm::Error; main prints "dancelm NAME: message" and exits 2.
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

std::vector<Command>& commands();

struct RegisterCommand {
  explicit RegisterCommand(Command command) { commands().push_back(std::move(command)); }
};

}  // namespace dancelm::cli
