// Scenario configuration for the examples: a JSON file (nlohmann/json) with command-line
// overrides, read through typed getters that name the file and the key in every error and
// reject keys nobody asked for (a typo must not silently run the paper's default).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <map>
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

  /// Deepest nesting of objects and arrays accepted in a file or a --set value (a scenario
  /// needs three levels; far deeper input is an error, not a stack overflow).
  static constexpr int max_depth = 32;

  /// Parses `path`; throws ConfigError naming the file (and the byte of a syntax error), also
  /// for a directory, an unreadable file, a duplicate key, an empty key or one containing a '.'
  /// (levels are nested objects), nesting deeper than max_depth, or a number out of the range
  /// of a double.
  static Config load(const std::string& path) {
    std::error_code error;
    if (std::filesystem::is_directory(path, error)) {
      throw ConfigError(path + ": cannot open the file (it is a directory)");
    }
    std::ifstream in(path, std::ios::binary);
    if (!in) throw ConfigError(path + ": cannot open the file");
    std::string text;
    try {
      std::ostringstream contents;
      contents << in.rdbuf();
      if (in.bad() || contents.bad()) throw ConfigError(path + ": cannot read the file");
      text = contents.str();
    } catch (const ConfigError&) {
      throw;
    } catch (const std::exception& e) {
      throw ConfigError(path + ": cannot read the file (" + e.what() + ")");
    }
    Config c;
    c.source_ = path;
    c.root_ = parse_json(text, path);
    if (!c.root_.is_object()) throw ConfigError(path + ": the top level must be an object");
    return c;
  }

  /// A configuration from text (tests and built-in defaults); checked as load() checks a file.
  static Config parse(const std::string& text, std::string source = "<text>") {
    Config c;
    c.source_ = std::move(source);
    c.root_ = parse_json(text, c.source_);
    if (!c.root_.is_object()) throw ConfigError(c.source_ + ": the top level must be an object");
    return c;
  }

  /// Applies `key.path=value` from the command line; the value is JSON (a number, true,
  /// [1, 2]) or else taken as a string. Throws ConfigError naming the assignment for an empty
  /// level in the key (".a", "a..b", "a."), a key deeper than max_depth levels, or a value that
  /// is JSON but not acceptable (a number beyond the range of a double, nesting too deep,
  /// duplicate keys).
  void set(const std::string& assignment) {
    const auto eq = assignment.find('=');
    if (eq == std::string::npos || eq == 0) {
      throw ConfigError("--set " + assignment + ": expected key.path=value");
    }
    const std::string key = assignment.substr(0, eq);
    const std::string text = assignment.substr(eq + 1);
    const std::vector<std::string> parts = split_key(key);
    for (const auto& part : parts) {
      if (part.empty()) {
        throw ConfigError("--set " + assignment + ": the key '" + key +
                          "' has an empty level (levels are separated by single dots)");
      }
    }
    if (parts.size() > static_cast<std::size_t>(max_depth)) {
      throw ConfigError("--set " + assignment.substr(0, 80) + "...: the key has " +
                        std::to_string(parts.size()) + " levels (at most " +
                        std::to_string(max_depth) + ")");
    }
    nlohmann::json value;
    try {
      value = parse_checked(text, "--set " + key);
    } catch (const nlohmann::json::parse_error&) {
      value = text;  // not JSON: a string
    }
    nlohmann::json* node = &root_;
    for (const auto& part : parts) {
      if (!node->is_object()) *node = nlohmann::json::object();
      node = &(*node)[part];
    }
    *node = std::move(value);
    overridden_.insert(key);
  }

  [[nodiscard]] const std::string& source() const { return source_; }

  /// The value at `key` (dots separate levels), or `fallback` when absent; checks the type and,
  /// for numbers, the range.
  template <class T>
  T get(const std::string& key, T fallback, Range range = {}) {
    used_.insert(key);
    if (!read_.count(key)) {
      read_.emplace(key, Entry{nlohmann::json(fallback), accepts<T>(range)});
      order_.push_back(key);
    }
    const nlohmann::json* node = find(key);
    if (!node) return fallback;
    T value;
    if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
      value = whole_number<T>(key, *node);
    } else {
      try {
        value = node->get<T>();
      } catch (const nlohmann::json::exception&) {
        fail(key, text_of(*node), "of type " + type_name<T>());
      }
    }
    if constexpr (std::is_arithmetic_v<T> && !std::is_same_v<T, bool>) {
      const auto v = static_cast<double>(value);
      const bool low = range.min_open ? !(v > range.min) : !(v >= range.min);
      if (!std::isfinite(v) || low || v > range.max) {
        std::ostringstream expected;
        expected << "finite";
        if (std::isfinite(range.min)) expected << ", " << (range.min_open ? "> " : ">= ") << range.min;
        if (std::isfinite(range.max)) expected << ", <= " << range.max;
        fail(key, text_of(*node), expected.str());
      }
    }
    return value;
  }

  /// A 3-vector, [x, y, z].
  Eigen::Vector3d get_vector3(const std::string& key, const Eigen::Vector3d& fallback) {
    const bool first = !read_.count(key);
    const auto v = get<std::vector<double>>(key, {fallback.x(), fallback.y(), fallback.z()});
    if (first) read_[key].accepts = "[x, y, z], numbers";
    if (v.size() != 3) fail(key, std::to_string(v.size()) + " numbers", "[x, y, z]");
    return {v[0], v[1], v[2]};
  }

  /// A sequence of numbers, each in `range`.
  std::vector<double> get_numbers(const std::string& key, std::vector<double> fallback,
                                  Range range = {}) {
    const bool first = !read_.count(key);
    auto v = get<std::vector<double>>(key, std::move(fallback));
    if (first) read_[key].accepts = "a list of numbers, each " + accepts<double>(range);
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
    std::string list;
    for (const char* option : choices) {
      list += std::string(list.empty() ? "" : " or ") + "\"" + option + "\"";
    }
    const bool first = !read_.count(key);
    const std::string v = get<std::string>(key, fallback);
    if (first) read_[key].accepts = list;
    for (const char* option : choices) {
      if (v == option) return v;
    }
    fail(key, "\"" + v + "\"", list);
  }

  /// Throws ConfigError for any key in the file or on the command line that no get() read.
  void reject_unknown_keys() const {
    std::vector<std::string> keys;
    collect(root_, keys);
    for (const auto& k : keys) {
      if (!used_.count(k)) {
        const std::string nearest = nearest_key(k);
        throw ConfigError(source_ + ": unknown key '" + k + "'" +
                          (overridden_.count(k) ? " (from --set)" : "") +
                          (nearest.empty() ? "" : "; did you mean '" + nearest + "'?") +
                          " (--print-config lists every key)");
      }
    }
  }

  /// Every key read so far with the value it had (given, or its default), nested as a file
  /// takes it: a run's resolved configuration, which --config runs again as it ran.
  [[nodiscard]] nlohmann::json resolved() const {
    nlohmann::json out = nlohmann::json::object();
    for (const auto& key : order_) {
      nlohmann::json* node = &out;
      for (const auto& part : split_key(key)) node = &(*node)[part];
      *node = value_or(key, read_.at(key).fallback);
    }
    return out;
  }

  /// Whether the file or --set gave `key` a value.
  [[nodiscard]] bool given(const std::string& key) const { return find(key) != nullptr; }

  /// The value the file or --set gave `key`, or `fallback` when none did.
  [[nodiscard]] nlohmann::json value_or(const std::string& key, nlohmann::json fallback) const {
    const nlohmann::json* node = find(key);
    return node ? *node : fallback;
  }

  /// What a key accepts and its default, as get() was asked for it.
  struct Entry {
    nlohmann::json fallback;  ///< the default the example passed
    std::string accepts;      ///< the type and range, or the choices
  };

  /// Every key get() was asked for so far, in the order asked, with its default and range.
  [[nodiscard]] std::vector<std::pair<std::string, Entry>> read_keys() const {
    std::vector<std::pair<std::string, Entry>> out;
    for (const auto& k : order_) out.emplace_back(k, read_.at(k));
    return out;
  }

  /// The key read so far nearest to `key`: the one with the fewest single-character edits, if
  /// that is at most a third of the key's length (at least 2), or the one whose last level is
  /// the same; empty if none is close.
  [[nodiscard]] std::string nearest_key(const std::string& key) const {
    std::string best;
    std::size_t best_distance = std::max<std::size_t>(2, key.size() / 3) + 1;
    for (const auto& k : order_) {
      const std::size_t d = edit_distance(key, k);
      if (d < best_distance) {
        best_distance = d;
        best = k;
      }
    }
    if (!best.empty()) return best;
    const auto last = [](const std::string& k) { return k.substr(k.rfind('.') + 1); };
    for (const auto& k : order_) {
      if (last(k) == last(key)) return k;
    }
    return {};
  }

  /// Levenshtein distance (insertions, deletions, substitutions).
  static std::size_t edit_distance(const std::string& a, const std::string& b) {
    std::vector<std::size_t> row(b.size() + 1);
    for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
    for (std::size_t i = 1; i <= a.size(); ++i) {
      std::size_t diagonal = row[0];
      row[0] = i;
      for (std::size_t j = 1; j <= b.size(); ++j) {
        const std::size_t above = row[j];
        row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
        diagonal = above;
      }
    }
    return row[b.size()];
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
  [[nodiscard]] std::string dump() const {
    return root_.dump(2, ' ', false, nlohmann::json::error_handler_t::replace);
  }

 private:
  [[noreturn]] void fail(const std::string& key, const std::string& value,
                         const std::string& expected) const {
    throw ConfigError(source_ + ": " + key + " = " + value + " (it should be " + expected + ")");
  }

  /// A value as JSON text for a message; bytes that are not UTF-8 (a --set value is taken as
  /// it comes) become U+FFFD instead of an exception.
  static std::string text_of(const nlohmann::json& node) {
    return node.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  }

  const nlohmann::json* find(const std::string& key) const {
    const nlohmann::json* node = &root_;
    for (const auto& part : split_key(key)) {
      if (!node->is_object() || !node->contains(part)) return nullptr;
      node = &(*node)[part];
    }
    return node;
  }

  /// The levels of a dotted key: "a.b" gives {"a", "b"}, ".a" gives {"", "a"}.
  static std::vector<std::string> split_key(const std::string& key) {
    std::vector<std::string> parts;
    std::size_t begin = 0;
    for (;;) {
      const auto dot = key.find('.', begin);
      parts.push_back(key.substr(begin, dot - begin));
      if (dot == std::string::npos) return parts;
      begin = dot + 1;
    }
  }

  /// Parses JSON text (comments allowed); throws ConfigError naming `source` for anything
  /// load() rejects.
  static nlohmann::json parse_json(const std::string& text, const std::string& source) {
    try {
      return parse_checked(text, source);
    } catch (const nlohmann::json::parse_error& e) {
      throw ConfigError(source + ": not valid JSON: " + e.what());
    }
  }

  /// As parse_json, but a syntax error stays a nlohmann::json::parse_error (so that --set can
  /// take a non-JSON value as a string). The checks run in the parser's callback, as the text
  /// is read: nlohmann's parser itself does not recurse, and nothing deeper than max_depth is
  /// ever built.
  static nlohmann::json parse_checked(const std::string& text, const std::string& source) {
    // Per open object: its keys so far and the latest one (the path of the current value).
    struct OpenObject {
      std::set<std::string> keys;
      std::string current;
    };
    std::vector<OpenObject> open;
    // The dotted path of the value being read: the latest key of every open object (objects
    // inside arrays take the array's key).
    const auto joined = [&open](std::size_t levels) {
      std::string p;
      for (std::size_t i = 0; i < levels; ++i) p += (i ? "." : "") + open[i].current;
      return p;
    };
    const auto path = [&](const std::string& last) {
      const std::string enclosing = joined(open.size() - 1);
      return enclosing.empty() ? last : enclosing + "." + last;
    };
    const nlohmann::json::parser_callback_t check = [&](int depth,
                                                        nlohmann::json::parse_event_t event,
                                                        nlohmann::json& parsed) {
      using Event = nlohmann::json::parse_event_t;
      if ((event == Event::object_start || event == Event::array_start) && depth >= max_depth) {
        throw ConfigError(source + ": nested deeper than " + std::to_string(max_depth) +
                          " levels, under '" + joined(open.size()) + "'");
      }
      if (event == Event::object_start) open.emplace_back();
      if (event == Event::object_end && !open.empty()) open.pop_back();
      if (event == Event::key && !open.empty()) {
        const std::string key = parsed.get<std::string>();
        if (key.empty()) {
          const std::string enclosing = joined(open.size() - 1);
          throw ConfigError(source + ": empty key " +
                            (enclosing.empty() ? "at the top level" : "under '" + enclosing + "'"));
        }
        if (key.find('.') != std::string::npos) {
          throw ConfigError(source + ": key '" + path(key) +
                            "' contains a '.' (nest objects instead: {\"a\": {\"b\": ...}})");
        }
        if (!open.back().keys.insert(key).second) {
          throw ConfigError(source + ": duplicate key '" + path(key) + "'");
        }
        open.back().current = key;
      }
      return true;
    };
    try {
      return nlohmann::json::parse(text, check, /*allow_exceptions=*/true,
                                   /*ignore_comments=*/true);
    } catch (const nlohmann::json::parse_error&) {
      throw;
    } catch (const nlohmann::json::exception& e) {
      // out_of_range 406: a number too large for a double, such as 1e999.
      throw ConfigError(source + ": " + e.what());
    }
  }

  /// Every leaf key of the tree, dotted (an empty object sets nothing and is not a key:
  /// --print-config writes one where all its keys are comments); without recursion (depth is bounded when parsing,
  /// but --set could still build a chain of levels).
  static void collect(const nlohmann::json& root, std::vector<std::string>& out) {
    std::vector<std::pair<const nlohmann::json*, std::string>> pending{{&root, ""}};
    while (!pending.empty()) {
      auto [node, prefix] = std::move(pending.back());
      pending.pop_back();
      if (node->is_object() && !node->empty()) {
        for (auto it = node->rbegin(); it != node->rend(); ++it) {
          pending.emplace_back(&*it, prefix.empty() ? it.key() : prefix + "." + it.key());
        }
      } else if (!prefix.empty() && !(node->is_object() && node->empty())) {
        out.push_back(std::move(prefix));
      }
    }
  }

  /// The whole number at `node` as a T, or a ConfigError naming the key when it is not one or
  /// T cannot hold it (never wrapped: 4294967297 is not an int, -1 not an unsigned).
  template <class T>
  T whole_number(const std::string& key, const nlohmann::json& node) const {
    const auto range_text = [] {
      return "a whole number in [" + std::to_string(std::numeric_limits<T>::min()) + ", " +
             std::to_string(std::numeric_limits<T>::max()) + "]";
    };
    if (!node.is_number_integer()) fail(key, text_of(node), "a whole number");
    if (node.is_number_unsigned()) {
      const auto v = node.get<std::uint64_t>();
      if (v > static_cast<std::uint64_t>(std::numeric_limits<T>::max())) {
        fail(key, text_of(node), range_text());
      }
      return static_cast<T>(v);
    }
    const auto v = node.get<std::int64_t>();
    if constexpr (std::is_signed_v<T>) {
      if (v < static_cast<std::int64_t>(std::numeric_limits<T>::min()) ||
          v > static_cast<std::int64_t>(std::numeric_limits<T>::max())) {
        fail(key, text_of(node), range_text());
      }
    } else {
      if (v < 0 || static_cast<std::uint64_t>(v) > std::numeric_limits<T>::max()) {
        fail(key, text_of(node), range_text());
      }
    }
    return static_cast<T>(v);
  }

  /// What get<T> with `range` accepts, in words.
  template <class T>
  static std::string accepts(const Range& range) {
    std::string text = type_name<T>();
    if constexpr (std::is_arithmetic_v<T> && !std::is_same_v<T, bool>) {
      const auto number = [](double v) {
        std::ostringstream out;
        out << v;
        return out.str();
      };
      if (std::isfinite(range.min)) text += (range.min_open ? ", > " : ", >= ") + number(range.min);
      if (std::isfinite(range.max)) text += ", <= " + number(range.max);
    }
    return text;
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
  std::map<std::string, Entry> read_;  // every key asked for, with its default and range
  std::vector<std::string> order_;     // read_'s keys in the order asked
};

}  // namespace amppi::examples
