// Scenario configuration for the examples: a JSON file (nlohmann/json) with command-line
// overrides, read through typed getters that name the file and the key in every error and
// reject keys nobody asked for (a typo must not silently run the paper's default).
#pragma once

#include <cmath>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <type_traits>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <nlohmann/json.hpp>

namespace amppi::examples {

/// A bad configuration: the message names the file and the key.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A numeric range check for Config::get.
struct Range {
  double min = -std::numeric_limits<double>::infinity();
  double max = std::numeric_limits<double>::infinity();
  bool min_open = false;  ///< min itself excluded
};
inline Range positive() { return {0.0, std::numeric_limits<double>::infinity(), true}; }
inline Range non_negative() { return {0.0, std::numeric_limits<double>::infinity(), false}; }
inline Range at_least(double v) { return {v, std::numeric_limits<double>::infinity(), false}; }
inline Range between(double lo, double hi) { return {lo, hi, false}; }

class Config {
 public:
  Config() = default;

  /// Parses `path`; throws ConfigError naming the file (and the byte of a syntax error).
  static Config load(const std::string& path) {
    std::ifstream in(path);
    if (!in) throw ConfigError(path + ": cannot open the file");
    Config c;
    c.source_ = path;
    try {
      c.root_ = nlohmann::json::parse(in, nullptr, true, /*ignore_comments=*/true);
    } catch (const nlohmann::json::parse_error& e) {
      throw ConfigError(path + ": not valid JSON: " + e.what());
    }
    if (!c.root_.is_object()) throw ConfigError(path + ": the top level must be an object");
    return c;
  }

  /// A configuration from text (tests and built-in defaults).
  static Config parse(const std::string& text, std::string source = "<text>") {
    Config c;
    c.source_ = std::move(source);
    try {
      c.root_ = nlohmann::json::parse(text, nullptr, true, true);
    } catch (const nlohmann::json::parse_error& e) {
      throw ConfigError(c.source_ + ": not valid JSON: " + e.what());
    }
    return c;
  }

  /// Applies `key.path=value` from the command line; the value is JSON (a number, true,
  /// [1, 2]) or else taken as a string.
  void set(const std::string& assignment) {
    const auto eq = assignment.find('=');
    if (eq == std::string::npos || eq == 0) {
      throw ConfigError("--set " + assignment + ": expected key.path=value");
    }
    const std::string key = assignment.substr(0, eq);
    const std::string text = assignment.substr(eq + 1);
    nlohmann::json value;
    try {
      value = nlohmann::json::parse(text);
    } catch (const nlohmann::json::parse_error&) {
      value = text;
    }
    nlohmann::json* node = &root_;
    std::size_t begin = 0;
    for (;;) {
      const auto dot = key.find('.', begin);
      const std::string part = key.substr(begin, dot - begin);
      if (!node->is_object()) *node = nlohmann::json::object();
      node = &(*node)[part];
      if (dot == std::string::npos) break;
      begin = dot + 1;
    }
    *node = value;
    overridden_.insert(key);
  }

  [[nodiscard]] const std::string& source() const { return source_; }

  /// The value at `key` (dots separate levels), or `fallback` when absent; checks the type and,
  /// for numbers, the range.
  template <class T>
  T get(const std::string& key, T fallback, Range range = {}) {
    used_.insert(key);
    const nlohmann::json* node = find(key);
    if (!node) return fallback;
    if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
      if (!node->is_number_integer()) fail(key, node->dump(), "a whole number");
    }
    T value;
    try {
      value = node->get<T>();
    } catch (const nlohmann::json::exception&) {
      fail(key, node->dump(), "of type " + type_name<T>());
    }
    if constexpr (std::is_arithmetic_v<T> && !std::is_same_v<T, bool>) {
      const auto v = static_cast<double>(value);
      const bool low = range.min_open ? !(v > range.min) : !(v >= range.min);
      if (!std::isfinite(v) || low || v > range.max) {
        std::ostringstream expected;
        expected << "finite";
        if (std::isfinite(range.min)) expected << ", " << (range.min_open ? "> " : ">= ") << range.min;
        if (std::isfinite(range.max)) expected << ", <= " << range.max;
        fail(key, node->dump(), expected.str());
      }
    }
    return value;
  }

  /// A 3-vector, [x, y, z].
  Eigen::Vector3d get_vector3(const std::string& key, const Eigen::Vector3d& fallback) {
    const auto v = get<std::vector<double>>(key, {fallback.x(), fallback.y(), fallback.z()});
    if (v.size() != 3) fail(key, std::to_string(v.size()) + " numbers", "[x, y, z]");
    return {v[0], v[1], v[2]};
  }

  /// A sequence of numbers, each in `range`.
  std::vector<double> get_numbers(const std::string& key, std::vector<double> fallback,
                                  Range range = {}) {
    auto v = get<std::vector<double>>(key, std::move(fallback));
    for (std::size_t i = 0; i < v.size(); ++i) {
      if (!std::isfinite(v[i]) || v[i] < range.min || v[i] > range.max ||
          (range.min_open && v[i] <= range.min)) {
        fail(key + "[" + std::to_string(i) + "]", std::to_string(v[i]), "in range");
      }
    }
    return v;
  }

  /// A string that must be one of `choices`; a ConfigError naming the key otherwise.
  std::string get_choice(const std::string& key, const std::string& fallback,
                         std::initializer_list<const char*> choices) {
    const std::string v = get<std::string>(key, fallback);
    std::string list;
    for (const char* option : choices) {
      if (v == option) return v;
      list += std::string(list.empty() ? "" : " or ") + "\"" + option + "\"";
    }
    fail(key, "\"" + v + "\"", list);
  }

  /// Throws ConfigError for any key in the file or on the command line that no get() read.
  void reject_unknown_keys() const {
    std::vector<std::string> keys;
    collect(root_, "", keys);
    for (const auto& k : keys) {
      if (!used_.count(k)) {
        throw ConfigError(source_ + ": unknown key '" + k + "'" +
                          (overridden_.count(k) ? " (from --set)" : ""));
      }
    }
  }

  /// Re-throws a library validation error (std::invalid_argument) with the file and section.
  template <class F>
  void validated(const std::string& section, F&& f) const {
    try {
      f();
    } catch (const std::invalid_argument& e) {
      throw ConfigError(source_ + ": " + section + ": " + e.what());
    }
  }

  /// The whole configuration as read (with overrides), for the run's log.
  [[nodiscard]] std::string dump() const { return root_.dump(2); }

 private:
  [[noreturn]] void fail(const std::string& key, const std::string& value,
                         const std::string& expected) const {
    throw ConfigError(source_ + ": " + key + " = " + value + " (it should be " + expected + ")");
  }

  const nlohmann::json* find(const std::string& key) const {
    const nlohmann::json* node = &root_;
    std::size_t begin = 0;
    for (;;) {
      const auto dot = key.find('.', begin);
      const std::string part = key.substr(begin, dot - begin);
      if (!node->is_object() || !node->contains(part)) return nullptr;
      node = &(*node)[part];
      if (dot == std::string::npos) return node;
      begin = dot + 1;
    }
  }

  static void collect(const nlohmann::json& node, const std::string& prefix,
                      std::vector<std::string>& out) {
    if (node.is_object() && !node.empty()) {
      for (const auto& [k, v] : node.items()) {
        collect(v, prefix.empty() ? k : prefix + "." + k, out);
      }
    } else if (!prefix.empty()) {
      out.push_back(prefix);
    }
  }

  template <class T>
  static std::string type_name() {
    if constexpr (std::is_same_v<T, bool>) return "boolean";
    else if constexpr (std::is_integral_v<T>) return "integer";
    else if constexpr (std::is_floating_point_v<T>) return "number";
    else if constexpr (std::is_same_v<T, std::string>) return "string";
    else return "list of numbers";
  }

  std::string source_ = "<defaults>";
  nlohmann::json root_ = nlohmann::json::object();
  std::set<std::string> used_;
  std::set<std::string> overridden_;
};

}  // namespace amppi::examples
