// The examples' command line: --config FILE, --set key=value (repeatable), --output FILE.csv,
// --realtime, --quiet, --help; and the success summary every example ends with.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <ios>
#include <iostream>
#include <new>
#include <stdexcept>
#include <string>
#include <system_error>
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

/// What a command line asks for: the options, or only the usage (--help).
struct CommandLine {
  Options options;
  bool help = false;  ///< --help or -h: print the usage and exit
};

/// Parses the arguments after the program name; throws ConfigError naming the argument for an
/// unknown one, a missing value, or a second --config (only one file is read, and silently
/// keeping the last would run a scenario nobody meant).
inline CommandLine parse_arguments(const std::vector<std::string>& args, const std::string& name) {
  CommandLine line;
  Options& o = line.options;
  o.output = name + ".csv";
  bool have_config = false;
  for (std::size_t i = 0; i < args.size(); ++i) {
    const std::string& arg = args[i];
    const auto value = [&]() -> std::string {
      if (i + 1 >= args.size()) throw ConfigError(arg + " needs a value");
      return args[++i];
    };
    if (arg == "--help" || arg == "-h") {
      line.help = true;
    } else if (arg == "--config") {
      const std::string path = value();
      if (have_config) {
        throw ConfigError("--config given twice ('" + o.config_path + "', then '" + path +
                          "'): give one file, and --set for single keys");
      }
      o.config_path = path;
      have_config = true;
      if (path.empty()) throw ConfigError("--config '': the file name is empty");
    } else if (arg == "--set") {
      o.overrides.push_back(value());
    } else if (arg == "--output") {
      o.output = value();
    } else if (arg == "--realtime") {
      o.realtime = true;
    } else if (arg == "--quiet") {
      o.quiet = true;
    } else {
      throw ConfigError("unknown argument '" + arg + "' (see --help)");
    }
  }
  return line;
}

/// Parses argv; prints usage and exits on --help, or a message and exit code 2 for a malformed
/// command line.
inline Options parse_options(int argc, char** argv, const char* what, const std::string& name) {
  CommandLine line;
  try {
    line = parse_arguments(std::vector<std::string>(argv + 1, argv + argc), name);
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "%s: %s\n", argv[0], e.what());
    std::exit(2);
  }
  if (line.help) {
    print_usage(argv[0], what);
    std::exit(0);
  }
  return line.options;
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

/// Runs `body`, turning every exception into a message: exit code 2 for a bad configuration or
/// parameter, and for a setting the machine cannot provide (memory, threads); 1 for any other
/// failure of the run. Nothing escapes to std::terminate.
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
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr,
                 "%s: out of memory: the settings need more memory than there is; lower "
                 "solver.rollouts, solver.steps, solver.iterations or solver.threads (the solver "
                 "keeps rollouts x steps x 6 doubles of samples, and a copy of the model per "
                 "thread)\n",
                 program);
    return 2;
  } catch (const std::ios_base::failure& e) {
    std::fprintf(stderr, "%s: input/output error: %s\n", program, e.what());
    return 1;
  } catch (const std::system_error& e) {
    std::fprintf(stderr,
                 "%s: system error: %s (if it came from starting the solver's threads: "
                 "solver.threads needs that many from the system; lower it)\n",
                 program, e.what());
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: error: %s\n", program, e.what());
    return 1;
  } catch (...) {
    std::fprintf(stderr, "%s: error: an exception that is not a std::exception\n", program);
    return 1;
  }
}

}  // namespace amppi::examples
