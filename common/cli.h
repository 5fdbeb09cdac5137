// Shared command-line scaffolding for the xparam executables (CLI11).
//
// Every stage: `--help` (inputs, outputs, every parameter with its default), `--version`,
// `-q/--quiet`, `-v/--verbose`, `--params FILE.json` (a flat JSON object of parameter values,
// keys = long flag names without dashes; flags given on the command line override it).
// Exceptions map to exit codes: InvalidInputError -> 3, UsageError/CLI errors -> 2,
// anything else -> 1, each reported as one line "xparam-<stage>: error: <message>".
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <string>

namespace xparam {

class StageApp {
 public:
  /// `name` is the executable name, e.g. "xparam-skeletonize".
  StageApp(const std::string& name, const std::string& description);

  CLI::App& app() { return app_; }

  /// Adds a required input file option (group "Inputs").
  CLI::Option* add_input(const std::string& flag, std::string& value, const std::string& doc,
                         bool required = true);
  /// Adds an output file option (group "Outputs").
  CLI::Option* add_output(const std::string& flag, std::string& value, const std::string& doc,
                          bool required = true);
  /// Adds a parameter with its default shown in --help (group "Parameters").
  template <typename T>
  CLI::Option* add_param(const std::string& flag, T& value, const std::string& doc) {
    return app_.add_option(flag, value, doc)->capture_default_str()->group("Parameters");
  }
  CLI::Option* add_flag_param(const std::string& flag, bool& value, const std::string& doc) {
    return app_.add_flag(flag, value, doc)->capture_default_str()->group("Parameters");
  }

  /// Parses argv, sets the log level and prefix, runs `body` and maps exceptions to exit codes.
  int run(int argc, char** argv, const std::function<void()>& body);

  const std::string& params_file() const { return params_file_; }

 private:
  std::string name_;
  CLI::App app_;
  std::string params_file_;
  bool quiet_ = false;
  bool verbose_ = false;
};

}  // namespace xparam
