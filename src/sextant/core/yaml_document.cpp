#include "sextant/core/yaml_document.hpp"

#include <sys/stat.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>
#include <string_view>

#include "sextant/core/error.hpp"

namespace sextant {
namespace {
std::string line_of(const std::string& where, const YAML::Mark& m) {
  return where + ":" + std::to_string(m.line + 1);
}

// Aliases are not copies: yaml-cpp shares the aliased node, and a walk follows every
// alias into it again, so 11 levels of 10 aliases in 600 bytes are 1e11 visits (hours,
// signals ignored). The walk counts its visits and stops at kMaxYamlVisits, far above
// what the largest ring a file may hold needs (200 000 elements of a few keys each).
constexpr std::size_t kMaxYamlVisits = 10'000'000;

void check_keys(const YAML::Node& node, const std::string& where, int depth, std::size_t& visits) {
  if (depth > 64) throw InputError(line_of(where, node.Mark()) + ": nested too deeply");
  if (++visits > kMaxYamlVisits)
    throw InputError(where + ": more than " + std::to_string(kMaxYamlVisits) +
                     " nodes once its aliases are followed (aliases of aliases multiply): not a scenario or ring");
  if (node.IsMap()) {
    std::set<std::string> seen;
    for (auto it = node.begin(); it != node.end(); ++it) {
      const YAML::Node k = it->first;
      if (!k.IsScalar())
        throw InputError(line_of(where, k.Mark()) + ": a key must be a plain name, not a list or a map");
      if (!seen.insert(k.Scalar()).second)
        throw InputError(line_of(where, k.Mark()) + ": key '" + k.Scalar() + "' appears twice in the same section");
      check_keys(it->second, where, depth + 1, visits);
    }
  } else if (node.IsSequence()) {
    for (const auto& item : node) check_keys(item, where, depth + 1, visits);
  }
}
}  // namespace

std::string read_text_file(const std::string& path, const char* what) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0)
    throw InputError(path + ": cannot open " + what + " (" + std::strerror(errno) + ")");
  if (S_ISDIR(st.st_mode)) throw InputError(path + ": is a directory, not a " + what);
  if (!S_ISREG(st.st_mode)) throw InputError(path + ": not a regular file (a " + what + " must be one)");
  if (static_cast<std::size_t>(st.st_size) > kMaxYamlFileBytes)
    throw InputError(path + ": " + std::to_string(st.st_size) + " bytes, more than a " + what + " may have (" +
                     std::to_string(kMaxYamlFileBytes) + ")");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open " + what + " (" + std::strerror(errno) + ")");
  std::string text;
  char buf[65536];
  while (in.read(buf, sizeof buf) || in.gcount() > 0) {
    text.append(buf, static_cast<std::size_t>(in.gcount()));
    if (text.size() > kMaxYamlFileBytes) throw InputError(path + ": larger than a " + std::string(what) + " may be");
  }
  if (in.bad()) throw InputError(path + ": cannot read " + what + " (" + std::strerror(errno) + ")");
  return text;
}

YAML::Node parse_yaml_document(const std::string& text, const std::string& where) {
  // A second document is found in the text: yaml-cpp 0.7's LoadAll loops forever (its
  // memory growing) on some malformed input, an unterminated flow map among them (found
  // by the ring-file fuzzer; fixed upstream after 0.8). A document starts with '---' and
  // ends with '...' at the start of a line.
  bool content = false, ended = false;
  std::size_t line = 0;
  for (std::size_t pos = 0; pos < text.size(); ++line) {
    std::size_t end = text.find('\n', pos);
    if (end == std::string::npos) end = text.size();
    const std::string_view l(text.data() + pos, end - pos);
    pos = end + 1;
    auto marker = [&](const char* m) {
      return l.substr(0, 3) == m && (l.size() == 3 || l[3] == ' ' || l[3] == '\t' || l[3] == '\r');
    };
    const std::size_t first = l.find_first_not_of(" \t\r");
    const bool blank = first == std::string_view::npos || l[first] == '#';
    if (marker("---") || (!blank && ended)) {
      if (content || ended)
        throw InputError(where + ":" + std::to_string(line + 1) +
                         ": a second YAML document ('---'): the file must hold one");
      if (marker("---")) {
        const std::string_view rest = l.substr(3);
        const std::size_t f = rest.find_first_not_of(" \t\r");
        content = f != std::string_view::npos && rest[f] != '#';
      }
      continue;
    }
    if (marker("...")) {
      ended = content;
      continue;
    }
    if (!blank && l[first] != '%') content = true;
  }
  // Flow collections nested deeper than any scenario needs overflow yaml-cpp's recursive
  // parser's stack ("[[[[..."): refused before parsing (quotes and comments skipped).
  {
    int depth = 0;
    char quote = 0;
    bool comment = false;
    std::size_t at_line = 1;
    for (std::size_t i = 0; i < text.size(); ++i) {
      const char ch = text[i];
      if (ch == '\n') {
        ++at_line;
        comment = false;
        continue;
      }
      if (comment) continue;
      if (quote) {
        if (ch == '\\' && quote == '"') ++i;
        else if (ch == quote) quote = 0;
        continue;
      }
      if (ch == '"' || ch == '\'') quote = ch;
      else if (ch == '#' && (i == 0 || text[i - 1] == ' ' || text[i - 1] == '\t' || text[i - 1] == '\n')) comment = true;
      else if (ch == '[' || ch == '{') {
        if (++depth > 64)
          throw InputError(where + ":" + std::to_string(at_line) + ": brackets nested more than 64 deep");
      } else if ((ch == ']' || ch == '}') && depth > 0) --depth;
    }
  }
  YAML::Node root;
  try {
    root = YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw InputError(where + ":" + std::to_string(e.mark.line + 1) + ":" + std::to_string(e.mark.column + 1) +
                     ": malformed YAML: " + e.msg);
  }
  std::size_t visits = 0;
  check_keys(root, where, 0, visits);
  return root;
}

YAML::Node load_yaml_file(const std::string& path, const char* what) {
  return parse_yaml_document(read_text_file(path, what), path);
}
}  // namespace sextant
