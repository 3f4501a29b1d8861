// dancelm: the command-line tool. Subcommands live in files of their own (command.h); this
// file lists them.
#include <algorithm>
#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include "base/error.h"
#include "command.h"

namespace dancelm::cli {
namespace {

// Every subcommand, in the order `dancelm --help` lists them.
const std::vector<Command>& commands() {
  static const std::vector<Command> all = {beats_command(), convert_command(), generate_command(),
                                           info_command(),  score_command(),   tokenize_command()};
  return all;
}

}  // namespace
}  // namespace dancelm::cli

static void print_overview() {
  const auto& all = dancelm::cli::commands();
  std::printf(
      "usage: dancelm COMMAND [ARGS...]\n\nA language model of dance: tokenize, convert, "
      "generate and score motion capture.\n\ncommands:\n");
  for (const auto& c : all) std::printf("  %-10s %s\n", c.name.c_str(), c.summary.c_str());
  std::printf("\n`dancelm COMMAND --help` describes one command.\n");
}

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  if (args.empty() || args[0] == "--help" || args[0] == "-h" || args[0] == "help") {
    print_overview();
    return args.empty() ? 2 : 0;
  }
  const auto& all = dancelm::cli::commands();
  auto it = std::find_if(all.begin(), all.end(), [&](const auto& c) { return c.name == args[0]; });
  if (it == all.end()) {
    std::fprintf(stderr, "dancelm: unknown command '%s' (see dancelm --help)\n", args[0].c_str());
    return 2;
  }
  std::vector<std::string> rest(args.begin() + 1, args.end());
  if (std::find(rest.begin(), rest.end(), "--help") != rest.end() ||
      std::find(rest.begin(), rest.end(), "-h") != rest.end()) {
    std::printf("%s\n", it->usage.c_str());
    return 0;
  }
  try {
    return it->run(rest);
  } catch (const dancelm::Error& e) {
    std::fprintf(stderr, "dancelm %s: %s\n", it->name.c_str(), e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "dancelm %s: internal error: %s\n", it->name.c_str(), e.what());
    return 1;
  }
}
