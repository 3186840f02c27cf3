// proxguard config check FILE [--set KEY=VALUE ...] | proxguard config schema [--markdown]
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "cli.hpp"
#include "commands.hpp"
#include "proxguard/config/config.hpp"
#include "proxguard/core/error.hpp"

namespace proxguard::tool {

namespace {

int print_schema(bool markdown) {
  const auto rows = config_schema();
  if (markdown) {
    std::cout
        << "| key | type | unit | default | rule | run time | description |\n|---|---|---|---|---|---|---|\n";
    for (const auto& r : rows) {
      std::cout << "| `" << r.key << "` | " << r.type << " | " << r.unit << " | `" << r.default_value
                << "` | " << r.rule << " | " << (r.runtime ? "yes" : "restart") << " | " << r.doc << " |\n";
    }
  } else {
    for (const auto& r : rows) {
      std::cout << r.key << "\t" << r.type << "\t" << r.unit << "\t" << r.default_value << "\t" << r.rule
                << "\t" << (r.runtime ? "runtime" : "restart") << "\t" << r.doc << "\n";
    }
  }
  return 0;
}

}  // namespace

Command add_config_command(CLI::App& parent) {
  struct Options {
    std::string file;
    std::vector<Override> overrides;
    bool markdown = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* app =
      parent.add_subcommand("config", "validate a config, print the effective config or the schema");
  app->require_subcommand(1);
  CLI::App* check = app->add_subcommand("check", "validate FILE, print the effective config (every key)");
  check->add_option("FILE", o->file, "configuration file (YAML)")->required();
  cli::add_set(*check, o->overrides);
  CLI::App* schema =
      app->add_subcommand("schema", "print the schema (key, type, unit, default, rule, run time)");
  schema->add_flag("--markdown", o->markdown, "as a Markdown table (docs/configuration.md)");
  return {app, [o, schema]() -> int {
            if (schema->parsed()) return print_schema(o->markdown);
            try {
              const Config cfg = load_config(o->file, o->overrides);
              std::cout << dump_config(cfg);
              return 0;
            } catch (const ConfigError& e) {
              std::cerr << e.what() << "\n";
              return 1;
            }
          }};
}

}  // namespace proxguard::tool
