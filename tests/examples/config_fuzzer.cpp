// libFuzzer target for the examples' configuration reader and command line (AMPPI_BUILD_FUZZERS,
// Clang only). The first byte picks what the rest is: a scenario file, --set assignments (one a
// line), or an argument list (arguments separated by NUL). It traps on anything but a clean
// result or a ConfigError that names the file, the --set key or a key that was read.
//   cmake -B build/fuzz -DCMAKE_CXX_COMPILER=clang++ -DAMPPI_BUILD_FUZZERS=ON
//   cmake --build build/fuzz --target examples_config_fuzzer && build/fuzz/.../examples_config_fuzzer -max_total_time=60
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "cli.hpp"
#include "config.hpp"
#include "settings.hpp"

namespace {

using amppi::examples::Config;
using amppi::examples::ConfigError;

[[noreturn]] void reject(const std::string& why) {
  std::fprintf(stderr, "config fuzzer: %s\n", why.c_str());
  __builtin_trap();
}

std::vector<std::string> split(const std::string& text, char separator) {
  std::vector<std::string> parts;
  std::size_t begin = 0;
  for (;;) {
    const auto end = text.find(separator, begin);
    parts.push_back(text.substr(begin, end - begin));
    if (end == std::string::npos) return parts;
    begin = end + 1;
  }
}

/// Reads every shared setting as the examples do; a ConfigError must start with `source`.
void read_everything(Config& c, const std::string& source) {
  try {
    amppi::examples::read_solver(c, 2.0, 3.0);
    amppi::examples::read_runtime(c);
    c.get<double>("task.duration", 40.0, amppi::examples::run_duration());
    c.reject_unknown_keys();
  } catch (const ConfigError& e) {
    if (std::string(e.what()).rfind(source + ": ", 0) != 0) reject(e.what());
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  const std::string text(reinterpret_cast<const char*>(data) + 1, size - 1);
  try {
    switch (data[0] % 3) {
      case 0: {
        Config c;
        try {
          c = Config::parse(text, "fuzz.json");
        } catch (const ConfigError& e) {
          if (std::string(e.what()).rfind("fuzz.json: ", 0) != 0) reject(e.what());
          return 0;
        }
        read_everything(c, "fuzz.json");
        break;
      }
      case 1: {
        Config c = Config::parse("{}", "<defaults>");
        for (const auto& assignment : split(text, '\n')) {
          try {
            c.set(assignment);
          } catch (const ConfigError& e) {
            if (std::string(e.what()).rfind("--set ", 0) != 0) reject(e.what());
            return 0;
          }
        }
        read_everything(c, "<defaults>");
        break;
      }
      default:
        try {
          amppi::examples::parse_arguments(split(text, '\0'), "fuzz");
        } catch (const ConfigError&) {
        }
        break;
    }
  } catch (const std::exception& e) {
    reject(std::string("not a ConfigError: ") + e.what());
  }
  return 0;
}
