// Tests of the examples' scenario configuration: malformed and out-of-range values are rejected
// with the file and the key named, unknown keys too, and overrides apply.
#include "checked_file.hpp"
#include "cli.hpp"
#include "config.hpp"
#include "settings.hpp"
#include "stop_signals.hpp"
#include "amppi/tasks/task_defaults.hpp"

#include <gtest/gtest.h>

#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <new>
#include <stdexcept>
#include <string>
#include <system_error>
#include <vector>

namespace amppi::examples {
namespace {

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

std::string write_file(const std::string& name, const std::string& text) {
  const std::string path = ::testing::TempDir() + name;
  std::ofstream(path) << text;
  return path;
}

TEST(Config, MalformedFileIsRejectedNamingIt) {
  const std::string path = write_file("broken.json", "{ \"solver\": { \"rollouts\": 20, } ");
  const std::string m = message_of([&] { Config::load(path); });
  EXPECT_NE(m.find(path), std::string::npos) << m;
  EXPECT_NE(m.find("not valid JSON"), std::string::npos) << m;
}

TEST(Config, OutOfRangeValueNamesFileAndKey) {
  const std::string path = write_file("range.json", R"({"solver": {"rollouts": 0}})");
  Config c = Config::load(path);
  const std::string m = message_of([&] { read_solver(c, 2.0, 3.0); });
  EXPECT_NE(m.find(path), std::string::npos) << m;
  EXPECT_NE(m.find("solver.rollouts = 0"), std::string::npos) << m;
}

TEST(Config, WrongTypeIsRejected) {
  Config c = Config::parse(R"({"solver": {"dt": "fast", "iterations": 2.5}})", "s.json");
  EXPECT_NE(message_of([&] { c.get<double>("solver.dt", 0.015); }).find("solver.dt"),
            std::string::npos);
  EXPECT_NE(message_of([&] { c.get<int>("solver.iterations", 10); }).find("whole number"),
            std::string::npos);
}

TEST(Config, UnknownKeysAreRejected) {
  Config c = Config::parse(R"({"solver": {"rolouts": 40}})", "typo.json");
  read_solver(c, 2.0, 3.0);
  const std::string m = message_of([&] { c.reject_unknown_keys(); });
  EXPECT_NE(m.find("typo.json: unknown key 'solver.rolouts'"), std::string::npos) << m;
  EXPECT_NE(m.find("did you mean 'solver.rollouts'?"), std::string::npos) << m;
}

TEST(Settings, TheExamplesDefaultsAreTheLibrarysTaskDefaults) {
  // One truth: the keys' defaults are task_solver_config and task_runtime_config.
  Config c = Config::parse("{}", "<defaults>");
  const SolverConfig read = read_solver(c, 2.0, 3.0);
  const SolverConfig library = task_solver_config(2.0, 3.0);
  EXPECT_EQ(read.rollouts, library.rollouts);
  EXPECT_EQ(read.iterations, library.iterations);
  EXPECT_EQ(read.steps, library.steps);
  EXPECT_EQ(read.dt, library.dt);
  EXPECT_EQ(read.inverse_temperature, library.inverse_temperature);
  EXPECT_EQ(read.step_size, library.step_size);
  EXPECT_EQ(read.caching_fraction, library.caching_fraction);
  EXPECT_EQ(read.smoothing_window, library.smoothing_window);
  EXPECT_EQ(read.smoothing_order, library.smoothing_order);
  EXPECT_EQ(read.noise_std, library.noise_std);
  EXPECT_EQ(read.input_min, library.input_min);
  EXPECT_EQ(read.input_max, library.input_max);
  EXPECT_EQ(read.weighting, library.weighting);
  const runtime::RuntimeConfig rt = read_runtime(c, false);
  const runtime::RuntimeConfig rt_library = task_runtime_config();
  EXPECT_EQ(rt.rates.release, rt_library.rates.release);
  EXPECT_EQ(rt.rates.controller, rt_library.rates.controller);
  EXPECT_EQ(rt.rates.plant, rt_library.rates.plant);
  EXPECT_EQ(rt.latency, rt_library.latency);
  EXPECT_EQ(rt.fixed_latency, rt_library.fixed_latency);
  EXPECT_EQ(rt.latency_margin, rt_library.latency_margin);
  EXPECT_EQ(rt.weight_observer_bandwidth, rt_library.weight_observer_bandwidth);
  EXPECT_EQ(rt.weight_estimation_gain, rt_library.weight_estimation_gain);
  EXPECT_EQ(rt.weight_estimation_limit, rt_library.weight_estimation_limit);
}

TEST(Config, UnknownKeySuggestsTheNearestOnlyWhenItIsNear) {
  Config c = Config::parse("{}", "near.json");
  read_runtime(c, false);
  c.get<double>("door.hinge_friction", 0.05);
  EXPECT_EQ(c.nearest_key("rates.controler"), "rates.controller");    // one letter
  EXPECT_EQ(c.nearest_key("door.hinge_fricton"), "door.hinge_friction");
  EXPECT_EQ(c.nearest_key("valve.hinge_friction"), "door.hinge_friction");  // same last level
  EXPECT_EQ(c.nearest_key("solver.threads"), "");  // far from anything read here
  EXPECT_EQ(Config::edit_distance("kitten", "sitting"), 3u);
  EXPECT_EQ(Config::edit_distance("", "abc"), 3u);
}

TEST(Config, ReadKeysKeepTheirDefaultsRangesAndChoices) {
  Config c = Config::parse(R"({"b": 2})", "keys.json");
  c.get<double>("b", 1.0, positive());
  c.get<int>("a.count", 3, between(1, 6));
  c.get_choice("a.side", "left", {"left", "right"});
  const auto keys = c.read_keys();
  ASSERT_EQ(keys.size(), 3u);
  EXPECT_EQ(keys[0].first, "b");  // in the order asked
  EXPECT_EQ(keys[0].second.fallback, 1.0);
  EXPECT_EQ(keys[0].second.accepts, "number, > 0");
  EXPECT_EQ(keys[1].second.accepts, "integer, >= 1, <= 6");
  EXPECT_EQ(keys[2].second.accepts, "\"left\" or \"right\"");
}

TEST(PrintConfig, TheAnnotatedFileReadsBackToTheSameValues) {
  // Every key solver and runtime read, plus a derived default, through --print-config's text
  // and back: each reads the same value, the derived one stays a comment (so it keeps
  // following), and a key given on the command line is written out.
  Config first = Config::parse("{}", "<defaults>");
  first.set("solver.rollouts=40");
  const SolverConfig solver = read_solver(first, 2.0, 3.0);
  const runtime::RuntimeConfig rt = read_runtime(first, false);
  first.get<double>("plant.am.mass", 4.4, positive());  // follows am.mass: a comment
  const std::string text = annotated_config(first, "amppi_test");
  EXPECT_EQ(text.find("(no description)"), std::string::npos) << text;
  EXPECT_NE(text.find("// default: follows am.mass (now 4.4)"), std::string::npos) << text;
  EXPECT_NE(text.find("// default: follows the machine's cores"), std::string::npos) << text;
  EXPECT_NE(text.find("\"rollouts\": 40"), std::string::npos) << text;
  Config second = Config::parse(text, "printed.json");
  const SolverConfig solver_again = read_solver(second, 2.0, 3.0);
  const runtime::RuntimeConfig rt_again = read_runtime(second, false);
  EXPECT_EQ(second.get<double>("plant.am.mass", 4.5, positive()), 4.5);  // not given: follows
  EXPECT_NO_THROW(second.reject_unknown_keys());
  EXPECT_EQ(solver_again.rollouts, 40);
  EXPECT_EQ(solver_again.iterations, solver.iterations);
  EXPECT_EQ(solver_again.threads, solver.threads);
  EXPECT_EQ(solver_again.noise_std, solver.noise_std);
  EXPECT_EQ(solver_again.inverse_temperature, solver.inverse_temperature);
  EXPECT_EQ(rt_again.latency, rt.latency);
  EXPECT_EQ(rt_again.fixed_latency, rt.fixed_latency);
  EXPECT_EQ(rt_again.weight_observer_bandwidth, rt.weight_observer_bandwidth);
  EXPECT_EQ(rt_again.rates.controller, rt.rates.controller);
  // Every key with a fixed default that the second reading was asked for was in the text.
  for (const auto& [key, entry] : second.read_keys()) {
    if (!key_meaning(key).follows.empty()) continue;  // a comment: it follows other keys
    EXPECT_TRUE(second.given(key)) << key;
  }
}

TEST(Config, LibraryValidationIsReportedWithTheFile) {
  Config c = Config::parse(R"({"solver": {"smoothing_window": 4}})", "sg.json");
  const std::string m = message_of([&] { read_solver(c, 2.0, 3.0); });
  EXPECT_NE(m.find("sg.json: solver:"), std::string::npos) << m;
  EXPECT_NE(m.find("smoothing_window"), std::string::npos) << m;
}

TEST(Config, DefaultsAreThePapersAndOverridesApply) {
  Config c = Config::parse("{}", "defaults");
  const SolverConfig paper = read_solver(c, 2.0, 3.0);
  EXPECT_EQ(paper.rollouts, 20);
  EXPECT_EQ(paper.iterations, 10);
  EXPECT_EQ(paper.steps, 66);
  EXPECT_DOUBLE_EQ(paper.dt, 0.015);
  EXPECT_DOUBLE_EQ(paper.inverse_temperature, 20.0);
  EXPECT_DOUBLE_EQ(paper.caching_fraction, 0.3);
  EXPECT_EQ(paper.smoothing_window, 21);
  EXPECT_DOUBLE_EQ(paper.noise_std[0] * paper.noise_std[0], 0.25);
  EXPECT_DOUBLE_EQ(paper.noise_std[3] * paper.noise_std[3], 0.75);
  c.set("solver.rollouts=40");
  c.set("latency.model=measured");
  EXPECT_EQ(read_solver(c, 2.0, 3.0).rollouts, 40);
  EXPECT_EQ(read_runtime(c).latency, runtime::Latency::measured);
  EXPECT_NO_THROW(c.reject_unknown_keys());
  c.set("latency.model=sometimes");
  EXPECT_NE(message_of([&] { read_runtime(c); }).find("latency.model"), std::string::npos);
}


/// The message of the ConfigError `f` throws; fails the test if it throws nothing or another type.
std::string config_error(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "not a ConfigError: " << e.what();
    return "";
  }
  ADD_FAILURE() << "no ConfigError";
  return "";
}

#define EXPECT_MENTIONS(message, text) \
  EXPECT_NE((message).find(text), std::string::npos) << "'" << (message) << "' lacks '" << (text) << "'"

TEST(Config, NumberBeyondADoubleNamesTheKey) {
  Config c = Config::parse("{}", "defaults");
  const std::string m = config_error([&] { c.set("solver.dt=1e999"); });
  EXPECT_MENTIONS(m, "solver.dt");
  const std::string path = write_file("huge.json", R"({"solver": {"dt": 1e309}})");
  const std::string f = config_error([&] { Config::load(path); });
  EXPECT_MENTIONS(f, path);
  EXPECT_MENTIONS(f, "1e309");
}

TEST(Config, DirectoryIsRejectedNamingIt) {
  const std::string dir = ::testing::TempDir();
  const std::string m = config_error([&] { Config::load(dir); });
  EXPECT_MENTIONS(m, dir);
  EXPECT_MENTIONS(m, "directory");
  EXPECT_MENTIONS(config_error([] { Config::load("/nonexistent/amppi.json"); }),
                  "/nonexistent/amppi.json: cannot open");
}

TEST(Config, WholeNumbersOutOfRangeAreRejectedNotWrapped) {
  for (const char* assignment : {"solver.rollouts=4294967297", "solver.threads=4294967298",
                                 "solver.rollouts=18446744073709551615",
                                 "solver.iterations=-4294967295", "solver.seed=-1",
                                 "solver.seed=18446744073709551616"}) {
    Config c = Config::parse("{}", "defaults");
    c.set(assignment);
    const std::string m = config_error([&] { read_solver(c, 2.0, 3.0); });
    const std::string key(assignment, std::string(assignment).find('='));
    EXPECT_MENTIONS(m, key + " = ");
  }
  Config c = Config::parse("{}", "defaults");
  c.set("solver.seed=4294967296");
  EXPECT_EQ(read_solver(c, 2.0, 3.0).seed, 4294967296u);
  c.set("solver.seed=18446744073709551615");
  EXPECT_EQ(read_solver(c, 2.0, 3.0).seed, 18446744073709551615u);
  c.set("estimate_noise.seed=18446744073709551615");
  EXPECT_EQ(read_runtime(c).noise_seed, 18446744073709551615u);
}

TEST(Config, EmptyKeyLevelsAreRejected) {
  for (const char* assignment : {".solver.rollouts=3", ".=1", "solver..rollouts=3", "solver.=3"}) {
    Config c = Config::parse("{}", "defaults");
    const std::string m = config_error([&] { c.set(assignment); });
    EXPECT_MENTIONS(m, std::string(assignment, std::string(assignment).find('=')));
    EXPECT_MENTIONS(m, "empty level");
  }
  EXPECT_MENTIONS(config_error([] { Config::parse(R"({"": {"solver": {"rollouts": 5}}})", "e.json"); }),
                  "e.json: empty key at the top level");
  EXPECT_MENTIONS(config_error([] { Config::parse(R"({"solver": {"": 5}})", "e.json"); }),
                  "e.json: empty key under 'solver'");
  // A dotted key in a file would match no getter and slip past the unknown-key check.
  EXPECT_MENTIONS(config_error([] { Config::parse(R"({"solver.rollouts": 5})", "d.json"); }),
                  "d.json: key 'solver.rollouts' contains a '.'");
}

TEST(Config, DeepNestingIsRejectedWithoutOverflowingTheStack) {
  const std::size_t depth = 100000;
  const std::string arrays = std::string(depth, '[') + std::string(depth, ']');
  std::string objects;
  for (std::size_t i = 0; i < depth; ++i) objects += "{\"a\":";
  objects += "1" + std::string(depth, '}');
  const std::string path = write_file("deep.json", "{\"x\": " + arrays + "}");
  EXPECT_MENTIONS(config_error([&] { Config::load(path); }), path + ": nested deeper than");
  EXPECT_MENTIONS(config_error([&] { Config::parse(objects, "o.json"); }),
                  "o.json: nested deeper than 32 levels, under 'a.a.a");
  Config c = Config::parse("{}", "defaults");
  EXPECT_MENTIONS(config_error([&] { c.set("solver.dt=" + arrays); }), "--set solver.dt");
  std::string long_key = "a";
  for (std::size_t i = 0; i < depth; ++i) long_key += ".a";
  EXPECT_MENTIONS(config_error([&] { c.set(long_key + "=1"); }), "levels (at most 32)");
  // 32 levels are fine, and so is their unknown-key report.
  std::string ok_key = "a";
  for (int i = 1; i < Config::max_depth; ++i) ok_key += ".a";
  c.set(ok_key + "=1");
  EXPECT_MENTIONS(config_error([&] { c.reject_unknown_keys(); }), "unknown key 'a.a.a");
}

TEST(Config, DuplicateKeysAreRejected) {
  EXPECT_MENTIONS(
      config_error([] { Config::parse(R"({"solver": {"rollouts": 1, "rollouts": 2}})", "dup.json"); }),
      "dup.json: duplicate key 'solver.rollouts'");
  EXPECT_MENTIONS(config_error([] { Config::parse(R"({"a": 1, "b": {}, "a": 2})", "dup.json"); }),
                  "dup.json: duplicate key 'a'");
  // The same name in different objects is not a duplicate.
  EXPECT_NO_THROW(Config::parse(R"({"a": {"x": 1}, "b": {"x": 2}, "c": [{"x": 1}, {"x": 2}]})"));
  Config c = Config::parse("{}", "defaults");
  EXPECT_MENTIONS(config_error([&] { c.set(R"(solver.dt={"a": 1, "a": 2})"); }),
                  "--set solver.dt: duplicate key 'a'");
}

// Found by the fuzz test: a --set value that is not UTF-8 is kept as a string, and printing it
// in the message threw nlohmann's type_error instead.
TEST(Config, ValueThatIsNotUtf8IsReportedNamingTheKey) {
  Config c = Config::parse("{}", "defaults");
  c.set("solver.dt=\xad\xb0");
  EXPECT_MENTIONS(config_error([&] { read_solver(c, 2.0, 3.0); }), "defaults: solver.dt = ");
  EXPECT_NO_THROW(static_cast<void>(c.dump()));
}

TEST(CommandLine, RepeatedConfigIsRejected) {
  const std::string m = config_error(
      [] { parse_arguments({"--config", "a.json", "--config", "b.json"}, "door"); });
  EXPECT_MENTIONS(m, "--config given twice ('a.json', then 'b.json')");
  EXPECT_MENTIONS(config_error([] { parse_arguments({"--set"}, "door"); }), "--set needs a value");
  EXPECT_MENTIONS(config_error([] { parse_arguments({"--fast"}, "door"); }),
                  "unknown argument '--fast'");
  const CommandLine line =
      parse_arguments({"--config", "a.json", "--set", "x=1", "--set", "y=2", "--quiet"}, "door");
  EXPECT_EQ(line.options.config_path, "a.json");
  EXPECT_EQ(line.options.overrides, (std::vector<std::string>{"x=1", "y=2"}));
  EXPECT_EQ(line.options.output, "door.csv");
  EXPECT_TRUE(line.options.quiet);
  EXPECT_FALSE(line.help);
}

TEST(Settings, SizesHaveUpperBoundsThatNameTheKey) {
  for (const char* assignment : {"solver.rollouts=2000000000", "solver.steps=2000000000",
                                 "solver.iterations=2000000000", "solver.threads=100000"}) {
    Config c = Config::parse("{}", "defaults");
    c.set(assignment);
    EXPECT_MENTIONS(config_error([&] { read_solver(c, 2.0, 3.0); }),
                    std::string(assignment, std::string(assignment).find('=')) + " = ");
  }
  Config c = Config::parse("{}", "defaults");
  c.set("solver.rollouts=1000000");
  c.set("solver.steps=1000");
  const std::string m = config_error([&] { read_solver(c, 2.0, 3.0); });
  EXPECT_MENTIONS(m, "solver.rollouts x solver.steps = 1000000 x 1000 would need 48 GB");
  c.set("solver.rollouts=400000");
  c.set("solver.steps=25");
  EXPECT_EQ(read_solver(c, 2.0, 3.0).rollouts, 400000);
}

TEST(Settings, RunDurationHasAnUpperBound) {
  Config c = Config::parse(R"({"task": {"duration": 1e17}})", "long.json");
  EXPECT_MENTIONS(config_error([&] { c.get<double>("task.duration", 40.0, run_duration()); }),
                  "long.json: task.duration = 1e+17 (it should be finite, > 0, <= 1e+06)");
  Config ok = Config::parse(R"({"task": {"duration": 1e6}})", "ok.json");
  EXPECT_EQ(ok.get<double>("task.duration", 40.0, run_duration()), 1e6);
}

TEST(GuardedMain, EveryExceptionBecomesAMessageAndAnExitCode) {
  EXPECT_EQ(guarded_main("p", [] { return 0; }), 0);
  EXPECT_EQ(guarded_main("p", []() -> int { throw ConfigError("x"); }), 2);
  EXPECT_EQ(guarded_main("p", []() -> int { throw std::invalid_argument("x"); }), 2);
  EXPECT_EQ(guarded_main("p", []() -> int { throw std::bad_alloc(); }), 2);
  EXPECT_EQ(guarded_main("p", []() -> int {
              throw std::system_error(std::make_error_code(std::errc::resource_unavailable_try_again));
            }),
            2);
  EXPECT_EQ(guarded_main("p", []() -> int { throw std::ios_base::failure("x"); }), 1);
  EXPECT_EQ(guarded_main("p", []() -> int { throw std::runtime_error("x"); }), 1);
  EXPECT_EQ(guarded_main("p", []() -> int { throw 42; }), 1);
}

TEST(CheckedFile, EveryFailureNamesTheFile) {
  // A folder that does not exist yet is made.
  const auto folder = std::filesystem::temp_directory_path() / "amppi_checked_file_test" / "sub";
  std::filesystem::remove_all(folder.parent_path());
  CheckedFile ok((folder / "log.csv").string());
  ok.stream() << "time\n";
  EXPECT_NO_THROW(ok.finish());
  EXPECT_TRUE(std::filesystem::exists(folder / "log.csv"));
  // A name longer than the file system allows (255 bytes) cannot be opened.
  const std::string long_name = (folder / (std::string(300, 'x') + ".csv")).string();
  try {
    CheckedFile bad(long_name);
    FAIL() << "no throw";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot write"), std::string::npos) << e.what();
  }
  // A full disk: the writes are lost, and finish() says so.
  if (std::filesystem::exists("/dev/full")) {
    CheckedFile full("/dev/full");
    for (int i = 0; i < 100000; ++i) full.stream() << "0123456789";
    EXPECT_THROW(full.finish(), ConfigError);
  }
  std::filesystem::remove_all(folder.parent_path());
}

TEST(CheckedFile, AnOutputThatTakesNoDataFailsBeforeTheRun) {
  // /dev/full opens but takes nothing: the header's flush finds it, before any run time is
  // spent, and check() finds a lost write as soon as the stream does.
  if (!std::filesystem::exists("/dev/full")) GTEST_SKIP() << "no /dev/full on this machine";
  CheckedFile full("/dev/full");
  full.stream() << "time,x\n";
  try {
    full.flush_and_check();
    FAIL() << "no throw";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("/dev/full: writing the file failed (No space left"),
              std::string::npos)
        << e.what();
  }
  EXPECT_THROW(full.check(), ConfigError);
}

TEST(Report, NoCriteriaIsNoSuccess) {
  EXPECT_EQ(report("x", std::vector<Criterion>{}), 1);
  EXPECT_EQ(report("x", std::vector<Criterion>{{"a", true, "ok"}}), 0);
  EXPECT_EQ(report("x", std::vector<Criterion>{{"a", true, "ok"}, {"b", false, "no"}}), 1);
}

TEST(Printable, ControlCharactersAreEscapedAndTextIsKept) {
  EXPECT_EQ(printable("door.width = 0.3"), "door.width = 0.3");
  EXPECT_EQ(printable("a\x1b[2Jb"), "a\\x1b[2Jb");
  EXPECT_EQ(printable("line\nnext\ttab\r\x7f"), "line\\nnext\\ttab\\x0d\\x7f");
  EXPECT_EQ(printable("\xc2\x9b" "31m"), "\\u009b31m");  // C1 CSI in UTF-8
  EXPECT_EQ(printable("\xc3\xa9t\xc3\xa9"), "\xc3\xa9t\xc3\xa9");  // other UTF-8 is kept
  EXPECT_EQ(printable(std::string("nul\0end", 7)), "nul\\x00end");
}

TEST(GuardedMain, AnInterruptedRunExitsAsTheSignalWould) {
  EXPECT_EQ(guarded_main("p", []() -> int { throw Interrupted(SIGINT, "interrupted"); }), 130);
  EXPECT_EQ(guarded_main("p", []() -> int { throw Interrupted(SIGTERM, "interrupted"); }), 143);
}

TEST(StopSignals, ASignalIsAFlagWhileOneExistsAndTheSecondEndsTheProcess) {
  {
    const StopSignals stop;
    EXPECT_FALSE(StopSignals::requested());
    std::raise(SIGTERM);
    EXPECT_TRUE(StopSignals::requested());
    EXPECT_EQ(StopSignals::signal(), SIGTERM);
    EXPECT_EQ(StopSignals::name(), "SIGTERM");
    // The handler was reset: the next SIGTERM would take the default action.
    struct sigaction now {};
    sigaction(SIGTERM, nullptr, &now);
    EXPECT_EQ(now.sa_handler, SIG_DFL);
  }
  // Destroyed, the previous actions are back and a new one starts unset.
  struct sigaction after {};
  sigaction(SIGINT, nullptr, &after);
  EXPECT_EQ(after.sa_handler, SIG_DFL);
  const StopSignals again;
  EXPECT_FALSE(StopSignals::requested());
}

TEST(Settings, RatesSubstepsAndWorkHaveUpperBounds) {
  Config plant = Config::parse(R"({"rates": {"plant": 1e9}})", "fast.json");
  EXPECT_MENTIONS(config_error([&] { read_runtime(plant); }), "fast.json: rates.plant = 1000000000.0 (it should be finite, > 0, <= 100000)");
  Config dt = Config::parse(R"({"solver": {"dt": 1e6}})", "dt.json");
  EXPECT_MENTIONS(config_error([&] { read_solver(dt, 2.0, 3.0); }), "dt.json: solver.dt = 1000000.0 (it should be finite, > 0, <= 1)");
  // Within each key's bounds, the run's work as a whole is bounded too.
  Config defaults = Config::parse("{}");
  const SolverConfig solver = read_solver(defaults, 2.0, 3.0);
  runtime::RuntimeConfig rt = read_runtime(defaults);
  rt.duration = 40.0;
  EXPECT_NO_THROW(check_run_work(solver, rt, 1));
  EXPECT_MENTIONS(config_error([&] { check_run_work(solver, rt, 1000); }),
                  "Bullet steps per plan");
  rt.duration = 1e6;
  rt.rates.plant = 1e4;
  EXPECT_MENTIONS(config_error([&] { check_run_work(solver, rt, 1); }),
                  "task.duration x rates.plant");
}

}  // namespace
}  // namespace amppi::examples
