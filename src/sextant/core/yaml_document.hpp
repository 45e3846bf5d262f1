#pragma once
// Reading one YAML document strictly, for scenario and ring files: the path must be a
// regular, readable file of bounded size; the text must hold exactly one document; every
// mapping key must be a plain scalar and appear once. Each violation is an InputError
// naming the file and line (a duplicate key would otherwise keep its first value and
// drop the second without a word).
#include <yaml-cpp/yaml.h>

#include <cstddef>
#include <string>

namespace sextant {
/// Largest scenario or ring file read (a larger one is refused before it is read).
inline constexpr std::size_t kMaxYamlFileBytes = 64u << 20;

/// The file's text; InputError for a directory, a device, an unreadable or oversized file.
/// `what` names the file's role in messages ("scenario file", "ring file").
std::string read_text_file(const std::string& path, const char* what);

/// One YAML document from `text`; `where` prefixes messages (usually the path).
YAML::Node parse_yaml_document(const std::string& text, const std::string& where);

/// read_text_file then parse_yaml_document.
YAML::Node load_yaml_file(const std::string& path, const char* what);
}  // namespace sextant
