#include "common/cli.h"

#include <exception>
#include <iostream>
#include <memory>

#include "common/error.h"
#include "common/log.h"
#include "common/version.h"

namespace protofind {

CLI::Validator InRange(double lo, double hi) {
  return CLI::Validator(
      [lo, hi](std::string& value) -> std::string {
        double v = 0.0;
        try {
          std::size_t used = 0;
          v = std::stod(value, &used);
          if (used != value.size()) throw std::invalid_argument(value);
        } catch (const std::exception&) {
          return "'" + value + "' is not a number";
        }
        if (!(v >= lo && v <= hi)) {
          return "'" + value + "' is outside the allowed range [" + CLI::detail::to_string(lo) +
                 ", " + CLI::detail::to_string(hi) + "]";
        }
        return {};
      },
      "in [" + CLI::detail::to_string(lo) + ", " + CLI::detail::to_string(hi) + "]");
}

int RunCommandLine(const std::string& program, const std::string& description,
                   const std::vector<Command>& commands, int argc, char** argv, bool single) {
  CLI::App app(description, program);
  app.set_version_flag("--version", std::string(program) + " " + kVersion);
  std::string log_level = "info";
  app.add_option("--log-level", log_level, "stderr log level: trace, debug, info, warn, error, off")
      ->capture_default_str();
  app.set_config("--config", "", "read options from a TOML/INI file (keys as the long flags)");

  std::function<int()> run;
  std::vector<std::function<int()>> runners(commands.size());
  std::vector<CLI::App*> subs;
  if (single) {
    runners[0] = commands[0].setup(app);
  } else {
    app.require_subcommand(1);
    for (std::size_t i = 0; i < commands.size(); ++i) {
      CLI::App* sub = app.add_subcommand(commands[i].name, commands[i].summary);
      runners[i] = commands[i].setup(*sub);
      subs.push_back(sub);
    }
  }

  try {
    app.parse(argc, argv);
  } catch (const CLI::Success& e) {
    return app.exit(e);  // --help, --version
  } catch (const CLI::ParseError& e) {
    app.exit(e);  // prints the message (and the usage) to stderr
    return static_cast<int>(ExitCode::kUsage);
  }

  if (single) {
    run = runners[0];
  } else {
    for (std::size_t i = 0; i < subs.size(); ++i) {
      if (subs[i]->parsed()) run = runners[i];
    }
  }

  try {
    InitLogging(log_level);
    return run();
  } catch (const Error& e) {
    std::cerr << program << ": error: " << e.what() << "\n";
    return static_cast<int>(e.code());
  } catch (const std::bad_alloc&) {
    std::cerr << program << ": error: out of memory\n";
    return static_cast<int>(ExitCode::kInternal);
  } catch (const std::exception& e) {
    std::cerr << program << ": internal error: " << e.what() << "\n";
    return static_cast<int>(ExitCode::kInternal);
  }
}

}  // namespace protofind
