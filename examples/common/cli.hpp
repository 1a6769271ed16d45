// The examples' command line: --config FILE, --set key=value (repeatable), --output FILE.csv,
// --realtime, --quiet, --help; and the success summary every example ends with.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

#include "config.hpp"

namespace amppi::examples {

struct Options {
  std::string config_path;  ///< empty: the built-in defaults (the paper's values)
  std::vector<std::string> overrides;
  std::string output = "";  ///< CSV log; NAME_plans.csv and NAME_meta.json go beside it
  bool realtime = false;
  bool quiet = false;
};

inline void print_usage(const char* program, const char* what) {
  std::printf(
      "%s: %s\n\n"
      "usage: %s [--config FILE.json] [--set key.path=value]... [--output FILE.csv]\n"
      "          [--realtime] [--quiet]\n\n"
      "  --config   scenario file; keys not given keep the paper's values\n"
      "  --set      override one key, e.g. --set solver.rollouts=40 (JSON values)\n"
      "  --output   CSV log (default: NAME.csv in the working directory)\n"
      "  --realtime run on the wall clock with a planner thread (default: simulated clock)\n"
      "  --quiet    no progress lines\n",
      program, what, program);
}

/// Parses argv; prints usage and exits on --help or a malformed command line.
inline Options parse_options(int argc, char** argv, const char* what, const std::string& name) {
  Options o;
  o.output = name + ".csv";
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const auto value = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s: %s needs a value\n", argv[0], arg.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (arg == "--help" || arg == "-h") {
      print_usage(argv[0], what);
      std::exit(0);
    } else if (arg == "--config") {
      o.config_path = value();
    } else if (arg == "--set") {
      o.overrides.push_back(value());
    } else if (arg == "--output") {
      o.output = value();
    } else if (arg == "--realtime") {
      o.realtime = true;
    } else if (arg == "--quiet") {
      o.quiet = true;
    } else {
      std::fprintf(stderr, "%s: unknown argument '%s' (see --help)\n", argv[0], arg.c_str());
      std::exit(2);
    }
  }
  return o;
}

/// The configuration the options describe: the file (if any) with the overrides applied.
inline Config load_config(const Options& o) {
  Config c = o.config_path.empty() ? Config::parse("{}", "<defaults>") : Config::load(o.config_path);
  for (const auto& s : o.overrides) c.set(s);
  return c;
}

/// One success criterion of an experiment.
struct Criterion {
  std::string name;
  bool passed = false;
  std::string detail;
};

/// Prints the criteria; returns the process exit code (0 when all passed).
inline int report(const std::string& experiment, const std::vector<Criterion>& criteria) {
  bool all = true;
  std::printf("\n%s: summary\n", experiment.c_str());
  for (const auto& c : criteria) {
    std::printf("  [%s] %s: %s\n", c.passed ? "PASS" : "FAIL", c.name.c_str(), c.detail.c_str());
    all = all && c.passed;
  }
  std::printf("%s: %s\n", experiment.c_str(), all ? "all criteria met" : "FAILED");
  return all ? 0 : 1;
}

/// Runs `body`, turning configuration errors into a message and exit code 2.
template <class F>
int guarded_main(const char* program, F&& body) {
  try {
    return body();
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "%s: configuration error: %s\n", program, e.what());
    return 2;
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "%s: invalid parameter: %s\n", program, e.what());
    return 2;
  }
}

}  // namespace amppi::examples
