// The guarded YAML file read of the loaders (yaml_file.hpp).
#include "proxguard/config/yaml_file.hpp"

#include <ios>
#include <system_error>

#include "proxguard/core/error.hpp"

namespace proxguard::detail {

YAML::Node load_yaml_file(const std::filesystem::path& file, const std::string& what,
                          const std::string& syntax_label) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(file, ec)) {
    throw ConfigError(file.string() + ": cannot read " + what + " (" +
                      (ec ? ec.message() : std::string("not a regular file")) + ")");
  }
  try {
    return YAML::LoadFile(file.string());
  } catch (const YAML::BadFile&) {
    throw ConfigError(file.string() + ": cannot read " + what + " (cannot open it)");
  } catch (const std::ios_base::failure& e) {
    throw ConfigError(file.string() + ": cannot read " + what + ": " + e.what());
  } catch (const YAML::ParserException& e) {
    throw ConfigError(syntax_label + ":" + std::to_string(e.mark.line + 1) + ":" +
                      std::to_string(e.mark.column + 1) + ": YAML syntax error: " + e.msg);
  } catch (const YAML::Exception& e) {
    throw ConfigError(file.string() + ": " + e.what());
  }
}

}  // namespace proxguard::detail
