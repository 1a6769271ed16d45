// Tests of the examples' scenario configuration: malformed and out-of-range values are rejected
// with the file and the key named, unknown keys too, and overrides apply.
#include "config.hpp"
#include "settings.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>
#include <string>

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

}  // namespace
}  // namespace amppi::examples
