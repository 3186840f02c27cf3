#include "cli.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "proxguard_git_commit.hpp"  // generated: PROXGUARD_GIT_COMMIT (cmake/GitCommit.cmake)

#ifndef PROXGUARD_VERSION
#error "PROXGUARD_VERSION (the project version) must be defined by the build"
#endif

namespace proxguard::cli {

namespace {

/// The deepest subcommand the command line selected (the App a misuse message is about).
const CLI::App& selected(const CLI::App& app) {
  for (const CLI::App* sub : app.get_subcommands()) {
    if (sub->parsed()) return selected(*sub);
  }
  return app;
}

}  // namespace

std::string version() {
  std::string v = PROXGUARD_VERSION;
  if (std::strlen(PROXGUARD_GIT_COMMIT) > 0) v += std::string("+git.") + PROXGUARD_GIT_COMMIT;
  return v;
}

void init_app(CLI::App& app) {
  app.set_help_flag("-h,--help", "print this help and exit");
  app.set_version_flag("--version", app.get_name() + " " + version(), "print the version and exit");
  app.get_formatter()->column_width(30);
}

CLI::Option* add_config(CLI::App& app, std::string& file, const std::string& help) {
  return app.add_option("--config", file, help)->type_name("FILE");
}

CLI::Option* add_set(CLI::App& app, std::vector<Override>& overrides) {
  const CLI::Validator key_value(
      [](std::string& arg) -> std::string {
        const auto eq = arg.find('=');
        if (eq == std::string::npos || eq == 0) return arg + ": expected KEY=VALUE (VALUE is parsed as YAML)";
        return {};
      },
      "", "KEY=VALUE");
  auto* opt = app.add_option_function<std::vector<std::string>>(
      "--set",
      [&overrides](const std::vector<std::string>& args) {
        for (const auto& a : args) overrides.push_back(parse_override(a));
      },
      "override one configuration key (VALUE is YAML; repeatable)");
  opt->check(key_value)->type_name("KEY=VALUE")->allow_extra_args(false);
  return opt;
}

CLI::Option* add_json(CLI::App& app, bool& json, const std::string& help) {
  return app.add_flag("--json", json, help);
}

std::string full_name(const CLI::App& app) {
  const CLI::App* parent = app.get_parent();
  return parent == nullptr ? app.get_name() : full_name(*parent) + " " + app.get_name();
}

std::string usage_line(const CLI::App& app) {
  std::string u = CLI::Formatter().make_usage(&app, full_name(app));
  while (!u.empty() && (u.back() == '\n' || u.front() == '\n')) {
    if (u.back() == '\n') u.pop_back();
    if (!u.empty() && u.front() == '\n') u.erase(0, 1);
  }
  return u;
}

int usage_error(const CLI::App& app, const std::string& message) {
  std::fprintf(stderr, "%s: %s\n%s\nRun '%s --help' for more information.\n", full_name(app).c_str(),
               message.c_str(), usage_line(app).c_str(), full_name(app).c_str());
  return kUsageExit;
}

std::optional<int> parse(CLI::App& app, int argc, char** argv) {
  try {
    app.parse(argc, argv);
    return std::nullopt;
  } catch (const CLI::CallForHelp&) {
    const CLI::App& sub = selected(app);
    std::string text = sub.get_parent() == nullptr ? sub.help() : sub.help(full_name(*sub.get_parent()));
    if (!text.empty() && text.back() != '\n') text += '\n';
    std::fputs(text.c_str(), stdout);
    return 0;
  } catch (const CLI::CallForAllHelp&) {
    std::fputs(app.help("", CLI::AppFormatMode::All).c_str(), stdout);
    return 0;
  } catch (const CLI::CallForVersion& e) {
    std::printf("%s\n", e.what());
    return 0;
  } catch (const CLI::RequiredError& e) {
    // CLI11 checks requirements before it reports leftover arguments: name them too, since an
    // unknown option or command is usually why the requirement is not met.
    std::string message = e.what();
    const auto extra = app.remaining(true);
    if (!extra.empty()) {
      std::string names;
      for (const auto& x : extra) names += (names.empty() ? "" : " ") + x;
      message = "unexpected argument(s): " + names + "; " + message;
    }
    return usage_error(selected(app), message);
  } catch (const CLI::ParseError& e) {
    return usage_error(selected(app), e.what());
  }
}

std::optional<double> to_finite(const std::string& text) {
  char* end = nullptr;
  const double x = std::strtod(text.c_str(), &end);
  if (text.empty() || end == nullptr || *end != '\0' || !std::isfinite(x)) return std::nullopt;
  return x;
}

CLI::Validator number(const std::string& rule, std::function<bool(double)> ok) {
  return CLI::Validator(
      [rule, ok = std::move(ok)](std::string& text) -> std::string {
        const auto x = to_finite(text);
        if (!x) return "'" + text + "' is not a finite number";
        if (ok && !ok(*x)) return text + ": must be " + rule;
        return {};
      },
      "NUMBER");
}

CLI::Validator integer(long long lo, long long hi, const std::string& rule) {
  return CLI::Validator(
      [lo, hi, rule](std::string& text) -> std::string {
        char* end = nullptr;
        errno = 0;
        const long long v = std::strtoll(text.c_str(), &end, 10);
        if (text.empty() || end == nullptr || *end != '\0' || errno != 0 || v < lo || v > hi) {
          return text + ": must be " +
                 (rule.empty() ? "an integer in " + std::to_string(lo) + ".." + std::to_string(hi) : rule);
        }
        return {};
      },
      "INT");
}

CLI::Validator one_of(const std::vector<std::string>& names) {
  std::string rule;
  for (std::size_t i = 0; i < names.size(); ++i) {
    rule += (i == 0 ? "" : i + 1 == names.size() ? " or " : ", ") + names[i];
  }
  std::string type;
  for (const auto& n : names) type += (type.empty() ? "" : "|") + n;
  return CLI::Validator(
      [names, rule](std::string& text) -> std::string {
        for (const auto& n : names) {
          if (text == n) return {};
        }
        return text + ": must be " + rule;
      },
      type);
}

}  // namespace proxguard::cli
