// The examples' command line: --config FILE, --set key=value (repeatable), --output FILE.csv,
// --realtime, --quiet, --print-config, --help; and the success summary every example ends with.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <exception>
#include <functional>
#include <ios>
#include <map>
#include <iostream>
#include <new>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "config.hpp"
#include "key_meanings.hpp"
#include "stop_signals.hpp"

namespace amppi::examples {

struct Options {
  std::string config_path;  ///< empty: the built-in defaults (the paper's values)
  std::vector<std::string> overrides;
  std::string output = "";  ///< CSV log; NAME_plans.csv and NAME_meta.json go beside it
  bool realtime = false;
  bool quiet = false;
  bool print_config = false;  ///< print every key with its default, range and meaning; no run
};

/// `text` with every control character written as an escape (\n, \t, \xNN; in UTF-8 also the
/// C1 controls U+0080-U+009F, as \u00NN): a message echoes values from a configuration file
/// that may come from anyone, and an escape sequence in one must not reach the terminal.
inline std::string printable(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  const auto hex = [&out](const char* prefix, unsigned v) {
    static constexpr char digits[] = "0123456789abcdef";
    out += prefix;
    out += digits[(v >> 4) & 0xf];
    out += digits[v & 0xf];
  };
  for (std::size_t i = 0; i < text.size(); ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c == '\n') {
      out += "\\n";
    } else if (c == '\t') {
      out += "\\t";
    } else if (c < 0x20 || c == 0x7f) {
      hex("\\x", c);
    } else if (c == 0xc2 && i + 1 < text.size() &&
               static_cast<unsigned char>(text[i + 1]) >= 0x80 &&
               static_cast<unsigned char>(text[i + 1]) <= 0x9f) {
      hex("\\u00", static_cast<unsigned char>(text[++i]));
    } else {
      out += static_cast<char>(c);
    }
  }
  return out;
}

/// Prints "program: prefix message" to stderr, the message through printable().
inline void print_error(const char* program, const char* prefix, std::string_view message) {
  std::fprintf(stderr, "%s: %s%s\n", printable(program).c_str(), prefix,
               printable(message).c_str());
}

inline void print_usage(const char* program, const char* what) {
  std::printf(
      "%s: %s\n\n"
      "usage: %s [--config FILE.json] [--set key.path=value]... [--output FILE.csv]\n"
      "          [--realtime] [--quiet] [--print-config]\n\n"
      "  --config   scenario file; keys not given keep the paper's values\n"
      "  --set      override one key, e.g. --set solver.rollouts=40 (JSON values)\n"
      "  --output   CSV log (default: NAME.csv in the working directory)\n"
      "  --realtime run on the wall clock with a planner thread (default: simulated clock)\n"
      "  --quiet    no progress lines\n"
      "  --print-config\n"
      "             print every key this example reads, with its default, what it accepts and\n"
      "             what it means, as a JSON file to edit and pass back with --config (the\n"
      "             defaults shown follow from --config and --set given with it); no run\n",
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
    } else if (arg == "--print-config") {
      o.print_config = true;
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
    print_error(argv[0], "", e.what());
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

/// The configuration as --print-config writes it: every key `c` was asked for, nested as the
/// file takes it, each under a comment with its meaning (key_meaning) and what it accepts, its
/// value the default (or the value `c` holds, when the file or --set gave one). A default
/// that follows other keys (KeyMeaning::follows; the plant's door mass follows door.mass)
/// is written as a comment unless given, so that editing those keys still moves it. The
/// parser takes comments, so the text is a --config file as it stands.
inline std::string annotated_config(const Config& c, const std::string& program) {
  // The keys as a tree, each level in the order its first key was read, so that an object
  // is written once even when its keys were read apart (task.* before and after solver.*).
  struct Node {
    std::vector<std::string> order;  // children, first seen first
    std::map<std::string, Node> children;
    const Config::Entry* entry = nullptr;  // a key's leaf
    std::string key;                       // the dotted key of a leaf
  };
  Node root;
  const auto keys = c.read_keys();
  for (const auto& [key, entry] : keys) {
    Node* node = &root;
    for (std::size_t begin = 0;;) {
      const auto dot = key.find('.', begin);
      const std::string part = key.substr(begin, dot - begin);
      if (!node->children.count(part)) node->order.push_back(part);
      node = &node->children[part];
      if (dot == std::string::npos) break;
      begin = dot + 1;
    }
    node->entry = &entry;
    node->key = key;
  }
  // Appended piece by piece: GCC 12's -Wrestrict misfires on chains of std::string + (bug
  // 105651).
  std::string out;
  out += "// ";
  out += program;
  out += " --print-config: every key it reads, with its default; edit and pass back\n";
  out += "// with --config FILE. Keys left out keep their defaults.\n{";
  const auto new_line = [&out](std::size_t depth) {
    out += '\n';
    out.append(2 * depth, ' ');
  };
  // Writes node's children at `depth`; returns whether it wrote a value (not only comments).
  const std::function<bool(const Node&, std::size_t)> write = [&](const Node& node,
                                                                   std::size_t depth) {
    bool first = true;
    std::size_t last_value_end = 0;  // where a ',' before the next entry goes (not in a comment)
    const auto separate = [&] {
      if (!first) out.insert(last_value_end, 1, ',');
    };
    for (const std::string& name : node.order) {
      const Node& child = node.children.at(name);
      if (!child.entry) {
        separate();
        new_line(depth);
        out += '"';
        out += name;
        out += "\": {";
        write(child, depth + 1);
        new_line(depth);
        out += '}';
        first = false;
        last_value_end = out.size();
        continue;
      }
      const KeyMeaning meaning = key_meaning(child.key);
      const std::string value =
          c.value_or(child.key, child.entry->fallback)
              .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
      const bool commented = !meaning.follows.empty() && !c.given(child.key);
      if (!commented) separate();
      new_line(depth);
      out += "// ";
      out += meaning.text.empty() ? std::string_view("(no description)") : meaning.text;
      out += "; ";
      out += child.entry->accepts;
      new_line(depth);
      if (commented) {
        // A default that follows other keys stays a comment, so that it keeps following them.
        out += "// default: follows ";
        out += meaning.follows;
        out += " (now ";
        out += value;
        out += ')';
        continue;
      }
      out += '"';
      out += name;
      out += "\": ";
      out += value;
      first = false;
      last_value_end = out.size();
    }
    return !first;
  };
  write(root, 1);
  out += "\n}\n";
  return out;
}

/// Ends reading the configuration: rejects keys nobody read (ConfigError, with the nearest
/// key); with --print-config prints annotated_config to stdout and returns true, and the
/// example exits without running.
inline bool finish_config(const Config& c, const Options& o, const std::string& program) {
  c.reject_unknown_keys();
  if (!o.print_config) return false;
  std::fputs(annotated_config(c, program).c_str(), stdout);
  std::fflush(stdout);
  return true;
}

/// One success criterion of an experiment (the interaction tasks use amppi::TaskCriterion,
/// which has the same fields).
struct Criterion {
  std::string name;     ///< what is judged
  bool passed = false;  ///< the verdict
  std::string detail;   ///< the measured value behind it
};

/// A task's criterion (amppi::TaskCriterion has the same fields) as the examples' own.
template <class C>
Criterion to_criterion(const C& c) {
  return {c.name, c.passed, c.detail};
}

/// Prints the criteria (each with name, passed and detail); returns the process exit code (0
/// when all passed, 1 otherwise, also for an empty list).
template <class C>
int report(const std::string& experiment, const std::vector<C>& criteria) {
  // No criterion is no verdict: a task that judged nothing has not succeeded.
  bool all = !criteria.empty();
  std::printf("\n%s: summary\n", experiment.c_str());
  for (const auto& c : criteria) {
    std::printf("  [%s] %s: %s\n", c.passed ? "PASS" : "FAIL", c.name.c_str(), c.detail.c_str());
    all = all && c.passed;
  }
  if (criteria.empty()) std::printf("  (no criteria: nothing was judged)\n");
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
  } catch (const Interrupted& e) {
    print_error(program, "", e.what());
    return e.exit_status();
  } catch (const ConfigError& e) {
    print_error(program, "configuration error: ", e.what());
    return 2;
  } catch (const std::invalid_argument& e) {
    print_error(program, "invalid parameter: ", e.what());
    return 2;
  } catch (const std::bad_alloc&) {
    print_error(program, "",
                "out of memory: the settings need more memory than there is; lower "
                "solver.rollouts, solver.steps, solver.iterations or solver.threads (the solver "
                "keeps rollouts x steps x 6 doubles of samples, and a copy of the model per "
                "thread)");
    return 2;
  } catch (const std::ios_base::failure& e) {
    print_error(program, "input/output error: ", e.what());
    return 1;
  } catch (const std::system_error& e) {
    print_error(program, "system error: ",
                std::string(e.what()) +
                    " (if it came from starting the solver's threads: solver.threads needs that "
                    "many from the system; lower it)");
    return 2;
  } catch (const std::exception& e) {
    print_error(program, "error: ", e.what());
    return 1;
  } catch (...) {
    print_error(program, "error: ", "an exception that is not a std::exception");
    return 1;
  }
}

}  // namespace amppi::examples
