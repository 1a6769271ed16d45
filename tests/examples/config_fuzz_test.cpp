// A seeded property test of the examples' configuration reader and command line: thousands of
// random and mutated JSON files, --set assignments and argument lists, from a fixed seed, so
// that every run tries the same inputs. Properties: nothing crashes or escapes as another
// exception type; every rejection is a ConfigError whose message names the file (or the --set
// key) and, for a value that is read, the key. The inputs that failed are printed.
#include "cli.hpp"
#include "config.hpp"
#include "settings.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <initializer_list>
#include <string>
#include <string_view>
#include <vector>

namespace amppi::examples {
namespace {

/// The pieces, concatenated (GCC 12 warns falsely about `"literal" + std::string` chains).
std::string cat(std::initializer_list<std::string_view> pieces) {
  std::string s;
  for (const auto piece : pieces) s.append(piece);
  return s;
}

/// A small portable generator (the standard distributions differ between libraries).
class Random {
 public:
  explicit Random(std::uint64_t seed) : state_(seed) {}
  std::uint64_t next() {  // splitmix64
    std::uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  std::size_t below(std::size_t n) { return static_cast<std::size_t>(next() % n); }
  bool chance(int percent) { return below(100) < static_cast<std::size_t>(percent); }
  template <class T>
  const T& pick(const std::vector<T>& v) { return v[below(v.size())]; }

 private:
  std::uint64_t state_;
};

// Every key the shared readers ask for; the fuzzer's keys and values are drawn around them.
const std::vector<std::string> kKeys = {
    "solver.rollouts", "solver.iterations", "solver.steps", "solver.dt", "solver.threads",
    "solver.seed", "solver.inverse_temperature", "solver.step_size", "solver.caching_fraction",
    "solver.smoothing_window", "solver.smoothing_order", "solver.linear_variance",
    "solver.angular_variance", "solver.linear_bound", "solver.angular_bound", "rates.release",
    "rates.controller", "rates.plant", "latency.model", "latency.fixed", "latency.scale",
    "latency.margin", "estimate_noise.position", "estimate_noise.attitude",
    "estimate_noise.velocity", "estimate_noise.seed", "task.duration", "task.position",
    "task.angles", "task.mode"};

const std::vector<std::string> kValues = {
    "0", "1", "-1", "2", "20", "66", "0.015", "1e999", "-1e999", "1e309", "1e-320", "4294967297",
    "4294967296", "2147483648", "-2147483649", "18446744073709551615", "18446744073709551616",
    "9223372036854775808", "-9223372036854775809", "2000000000", "1e17", "1e6", "0.5", "10",
    "true", "false", "null", "\"fixed\"", "\"measured\"", "\"x\"", "[]", "[1, 2, 3]", "[1, 2]",
    "[1e999]", "{}", "{\"a\": 1}", "{\"a\": 1, \"a\": 2}", "{\"\": 1}", "{\"a.b\": 1}", "NaN",
    "nan", "inf", "-0", "0x10", "1.", ".5", "1e", "\"\\u0000\"", "[[[[[[", "]]]", "\"",
    "/* c */ 3", "// x\n4"};

/// The leaf names of kKeys: a message about a value read must contain one of them (or be an
/// unknown-key report).
bool names_a_key(const std::string& message) {
  if (message.find("unknown key '") != std::string::npos) return true;
  for (const auto& key : kKeys) {
    if (message.find(key.substr(key.find('.') + 1)) != std::string::npos) return true;
  }
  return false;
}

std::string nested(Random& r, int depth) {
  std::string s;
  for (int i = 0; i < depth; ++i) s += r.chance(50) ? "[" : "{\"k\": ";
  s += r.pick(kValues);
  // Left open: the parser must reject it (or the depth check first).
  return s;
}

/// A valid scenario file with random keys from kKeys and values from kValues.
std::string random_file(Random& r) {
  std::string text = "{";
  const std::size_t sections = r.below(4);
  const std::vector<std::string> names = {"solver", "rates", "latency", "estimate_noise", "task", ""};
  for (std::size_t s = 0; s < sections; ++s) {
    if (s) text += ", ";
    text += cat({"\"", r.pick(names), "\": {"});
    const std::size_t entries = r.below(5);
    for (std::size_t e = 0; e < entries; ++e) {
      if (e) text += ", ";
      const std::string& key = r.pick(kKeys);
      text += cat({"\"", key.substr(key.find('.') + 1), "\": ", r.pick(kValues)});
    }
    text += "}";
  }
  return text + "}";
}

/// Mutates text: byte flips, insertions of syntax, deletions, repetitions, deep nesting.
std::string mutate(Random& r, std::string text) {
  const std::size_t edits = 1 + r.below(4);
  const std::string syntax = "{}[]\",:.\\/*-+eE0123456789 \n\t";
  for (std::size_t i = 0; i < edits; ++i) {
    const std::size_t at = text.empty() ? 0 : r.below(text.size() + 1);
    switch (r.below(7)) {
      case 0: text.insert(at, 1, syntax[r.below(syntax.size())]); break;
      case 1: if (at < text.size()) text.erase(at, 1 + r.below(4)); break;
      case 2: if (at < text.size()) text[at] = static_cast<char>(r.below(256)); break;
      case 3: text.insert(at, r.pick(kValues)); break;
      case 4: text.insert(at, nested(r, static_cast<int>(r.below(r.chance(5) ? 5000 : 60)))); break;
      case 5: if (at < text.size()) text.insert(at, text.substr(at, r.below(20))); break;
      default: text.insert(at, cat({"\"", r.pick(kKeys), "\": "})); break;
    }
  }
  return text;
}

std::string random_assignment(Random& r) {
  std::string key = r.pick(kKeys);
  switch (r.below(8)) {
    case 0: key.insert(0, "."); break;
    case 1: key += "."; break;
    case 2: key.insert(key.find('.'), "."); break;
    case 3: key = r.chance(50) ? "." : ""; break;
    case 4:  // now and then far deeper than max_depth
      for (std::size_t i = r.below(r.below(1000) == 0 ? 100000 : 50); i > 0; --i) key += ".a";
      break;
    default: break;
  }
  std::string value = r.pick(kValues);
  if (r.chance(30)) value = mutate(r, value);
  return cat({key, r.chance(97) ? "=" : "", value});
}

struct Tally {
  std::size_t inputs = 0, accepted = 0, rejected = 0;
};

/// Reads every shared setting, as the examples do, then rejects unknown keys.
void read_everything(Config& c) {
  read_solver(c, 2.0, 3.0);
  read_runtime(c);
  c.get<double>("task.duration", 40.0, run_duration());
  c.get_vector3("task.position", Eigen::Vector3d::Zero());
  c.get_numbers("task.angles", {1.0}, non_negative());
  c.get_choice("task.mode", "a", {"a", "b"});
  c.reject_unknown_keys();
}

/// Runs `f`; a ConfigError must satisfy `names`, anything else fails the test.
template <class F, class N>
void expect_clean(Tally& t, const std::string& input, F&& f, N&& names) {
  ++t.inputs;
  try {
    f();
    ++t.accepted;
  } catch (const ConfigError& e) {
    ++t.rejected;
    if (!names(std::string(e.what()))) {
      ADD_FAILURE() << "message names no key: '" << e.what() << "' for input '"
                    << input.substr(0, 200) << "'";
    }
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not a ConfigError: " << e.what() << " for input '" << input.substr(0, 200)
                  << "'";
  }
}

constexpr std::uint64_t kSeed = 20261216;

TEST(ConfigFuzz, RandomFilesAreReadOrRejectedNamingTheFileAndKey) {
  Random r(kSeed);
  Tally t;
  const auto start = std::chrono::steady_clock::now();
  const std::string source = "fuzz.json";
  for (int i = 0; i < 20000; ++i) {
    std::string text = random_file(r);
    if (r.chance(70)) text = mutate(r, text);
    bool parsed = false;
    Config c;
    expect_clean(
        t, text,
        [&] {
          c = Config::parse(text, source);
          parsed = true;
        },
        [&](const std::string& m) { return m.rfind(source + ": ", 0) == 0; });
    if (!parsed) continue;
    expect_clean(t, text, [&] { read_everything(c); }, [&](const std::string& m) {
      return m.rfind(source + ": ", 0) == 0 && names_a_key(m);
    });
  }
  // A few hundred through the file system, as --config reads them.
  const std::string path = ::testing::TempDir() + "amppi_fuzz.json";
  for (int i = 0; i < 300; ++i) {
    const std::string text = mutate(r, random_file(r));
    std::ofstream(path, std::ios::binary) << text;
    expect_clean(t, text, [&] { Config::load(path); },
                 [&](const std::string& m) { return m.rfind(path + ": ", 0) == 0; });
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("config fuzz (files): %zu executions (%zu accepted, %zu clean rejections) in %.2f s\n",
              t.inputs, t.accepted, t.rejected, seconds);
  EXPECT_GT(t.accepted, 1000u);  // the generator reaches the readers, not only the parser
  EXPECT_GT(t.rejected, 1000u);
}

TEST(ConfigFuzz, RandomAssignmentsAreAppliedOrRejectedNamingTheKey) {
  Random r(kSeed + 1);
  Tally t;
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < 20000; ++i) {
    Config c = Config::parse("{}", "<defaults>");
    std::vector<std::string> assignments;
    bool applied = true;
    for (std::size_t n = 1 + r.below(3); n > 0; --n) {
      assignments.push_back(random_assignment(r));
      const std::string& a = assignments.back();
      bool ok = false;
      expect_clean(
          t, a,
          [&] {
            c.set(a);
            ok = true;
          },
          [&](const std::string& m) { return m.rfind("--set ", 0) == 0; });
      applied = applied && ok;
    }
    if (!applied) continue;
    std::string all;
    for (const auto& a : assignments) all += a + " ";
    expect_clean(t, all, [&] { read_everything(c); }, [&](const std::string& m) {
      return m.rfind("<defaults>: ", 0) == 0 && names_a_key(m);
    });
  }
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("config fuzz (--set): %zu executions (%zu accepted, %zu clean rejections) in %.2f s\n",
              t.inputs, t.accepted, t.rejected, seconds);
  EXPECT_GT(t.accepted, 1000u);
  EXPECT_GT(t.rejected, 1000u);
}

TEST(ConfigFuzz, RandomCommandLinesAreParsedOrRejectedNamingTheArgument) {
  Random r(kSeed + 2);
  Tally t;
  const std::vector<std::string> words = {"--config", "--set", "--output", "--realtime",
                                          "--quiet", "--help", "-h", "--", "-", "", "a.json",
                                          "solver.rollouts=3", "--Config", "--set=x"};
  for (int i = 0; i < 20000; ++i) {
    std::vector<std::string> args;
    for (std::size_t n = r.below(6); n > 0; --n) args.push_back(r.pick(words));
    std::string line;
    for (const auto& a : args) line += cat({"'", a, "' "});
    // Named means quoted ('--Config', '' for an empty one), or an option at the end of the
    // line said to need its value: a bare find would take the '-' of any message for '-'.
    expect_clean(t, line, [&] { parse_arguments(args, "fuzz"); }, [&](const std::string& m) {
      for (const auto& a : args) {
        if (m.find("'" + a + "'") != std::string::npos) return true;
      }
      return !args.empty() && m == args.back() + " needs a value";
    });
  }
  std::printf("command-line fuzz: %zu executions (%zu accepted, %zu clean rejections)\n", t.inputs,
              t.accepted, t.rejected);
  EXPECT_GT(t.rejected, 1000u);
}

}  // namespace
}  // namespace amppi::examples
