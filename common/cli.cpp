#include "common/cli.h"

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include <fstream>
#include <sstream>

#include "common/errors.h"
#include "common/json_io.h"
#include "common/log.h"

namespace xparam {
namespace {

// Reads a flat JSON object {"flag-name": value, ...} as CLI11 configuration.
class JsonParamsConfig : public CLI::Config {
 public:
  std::string to_config(const CLI::App*, bool, bool, std::string) const override { return "{}"; }

  std::vector<CLI::ConfigItem> from_config(std::istream& input) const override {
    std::stringstream ss;
    ss << input.rdbuf();
    json j;
    try {
      j = json::parse(ss.str());
    } catch (const json::parse_error& e) {
      throw CLI::ParseError("--params: not valid JSON (byte " + std::to_string(e.byte) + ")",
                            kExitInvalidInput);
    }
    if (!j.is_object()) throw CLI::ParseError("--params: expected a JSON object", kExitInvalidInput);
    std::vector<CLI::ConfigItem> items;
    for (auto it = j.begin(); it != j.end(); ++it) {
      CLI::ConfigItem item;
      item.name = it.key();
      const json& v = it.value();
      if (v.is_array()) {
        for (const auto& e : v) item.inputs.push_back(e.is_string() ? e.get<std::string>() : e.dump());
      } else if (v.is_boolean()) {
        item.inputs.push_back(v.get<bool>() ? "true" : "false");
      } else if (v.is_string()) {
        item.inputs.push_back(v.get<std::string>());
      } else if (v.is_object()) {
        throw CLI::ParseError("--params: nested object for \"" + it.key() + "\" is not supported",
                              kExitInvalidInput);
      } else {
        item.inputs.push_back(v.dump());
      }
      items.push_back(std::move(item));
    }
    return items;
  }
};

}  // namespace

StageApp::StageApp(const std::string& name, const std::string& description)
    : name_(name), app_(description, name) {
  app_.set_version_flag("--version", std::string(name) + " " + xparam_version());
  app_.add_flag("-q,--quiet", quiet_, "Print only errors");
  app_.add_flag("-v,--verbose", verbose_, "Print detailed progress");
  app_.config_formatter(std::make_shared<JsonParamsConfig>());
  app_.set_config("--params", "", "Read parameter values from a JSON object (flags override it)");
  app_.allow_config_extras(false);
  app_.get_formatter()->column_width(36);
}

CLI::Option* StageApp::add_input(const std::string& flag, std::string& value,
                                 const std::string& doc, bool required) {
  auto* o = app_.add_option(flag, value, doc)->group("Inputs");
  if (required) o->required();
  return o;
}

CLI::Option* StageApp::add_output(const std::string& flag, std::string& value,
                                  const std::string& doc, bool required) {
  auto* o = app_.add_option(flag, value, doc)->group("Outputs");
  if (required) o->required();
  return o;
}

namespace {
// Keeps freed memory in the process instead of returning it to the kernel at once: the stages
// allocate and free the same MB-sized arrays every iteration, and on this project's VMs the page
// faults of fresh memory cost 5-10 % of a stage (horse0->horse5, medians of 3: reproject 1.48 ->
// 1.39 s, smooth 0.33 -> 0.31 s, relax 0.56 -> 0.54 s). Peak memory grows by at most the pad.
void keep_freed_memory() {
#if defined(__GLIBC__)
  mallopt(M_MMAP_THRESHOLD, 256 << 20);  // large blocks from the heap, not fresh mappings
  mallopt(M_TRIM_THRESHOLD, 1 << 30);    // no trimming of the heap's top
  mallopt(M_TOP_PAD, 64 << 20);          // and growing it in large steps
#endif
}
}  // namespace

int StageApp::run(int argc, char** argv, const std::function<void()>& body) {
  keep_freed_memory();
  set_log_prefix(name_);
  try {
    app_.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app_.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app_.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app_.exit(e);
  } catch (const CLI::FileError& e) {
    log_error(std::string(e.what()));
    return kExitInvalidInput;
  } catch (const CLI::ParseError& e) {
    log_error(std::string(e.what()) + " (see --help)");
    return e.get_exit_code() == kExitInvalidInput ? kExitInvalidInput : kExitUsage;
  }
  set_log_level(quiet_ ? LogLevel::kQuiet : (verbose_ ? LogLevel::kVerbose : LogLevel::kInfo));
  try {
    body();
  } catch (const InvalidInputError& e) {
    log_error(e.what());
    return kExitInvalidInput;
  } catch (const UsageError& e) {
    log_error(std::string(e.what()) + " (see --help)");
    return kExitUsage;
  } catch (const std::exception& e) {
    log_error(e.what());
    return kExitFailure;
  }
  return kExitOk;
}

}  // namespace xparam
