#pragma once
// The `stepover` binary is a thin dispatcher: each subcommand lives in its own
// cmd_*.cc and registers itself here. `setup` adds the subcommand's options to `sub`
// and returns the function that runs it (returning the exit code).
#include <functional>
#include <string>

#include <CLI/CLI.hpp>

namespace stepover::app {

using Runner = std::function<int()>;
using CommandSetup = std::function<Runner(CLI::App& sub)>;

struct CommandRegistrar {
  CommandRegistrar(const std::string& name, const std::string& help, CommandSetup setup);
};

// Adds the common `--threads N` option (0 = all cores) to `sub`, bound to `threads`.
void AddThreadsOption(CLI::App& sub, int& threads);

}  // namespace stepover::app
