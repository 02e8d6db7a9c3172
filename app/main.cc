// stepover: one program, subcommands per the contract (render, measure, dataset,
// eval, check, ...). Exit codes: 0 success, 1 failed check, 2 bad usage or input.
#include <cstdio>
#include <map>
#include <memory>

#include <opencv2/core.hpp>

#include "app/command.h"
#include "core/environment.h"
#include "core/error.h"

namespace stepover::app {
namespace {
struct Entry {
  std::string help;
  CommandSetup setup;
};
std::map<std::string, Entry>& Registry() {
  static std::map<std::string, Entry> r;
  return r;
}
}  // namespace

CommandRegistrar::CommandRegistrar(const std::string& name, const std::string& help, CommandSetup setup) {
  Registry()[name] = Entry{help, std::move(setup)};
}

void AddThreadsOption(CLI::App& sub, int& threads) {
  sub.add_option("--threads", threads, "Worker threads (0 = all cores)")->check(CLI::NonNegativeNumber);
}

}  // namespace stepover::app

int main(int argc, char** argv) {
  using namespace stepover::app;
  stepover::ConfigureProcessAllocator();
  CLI::App app{"stepover: measure obstacles from stereo vision, render ground-truth datasets, evaluate accuracy"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("stepover 0.1.0 (git ") + stepover::BuildRevision() + ")");
  std::map<CLI::App*, Runner> runners;
  for (auto& [name, entry] : Registry()) {
    CLI::App* sub = app.add_subcommand(name, entry.help);
    runners[sub] = entry.setup(*sub);
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "stepover: %s (see --help)\n", e.what());
    return 2;
  }
  try {
    for (auto& [sub, run] : runners)
      if (sub->parsed()) return run();
  } catch (const stepover::InputError& e) {
    std::fprintf(stderr, "stepover: %s\n", e.what());
    return 2;
  } catch (const cv::Exception& e) {
    std::fprintf(stderr, "stepover: OpenCV error: %s\n", e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "stepover: error: %s\n", e.what());
    return 2;
  }
  return 2;
}
