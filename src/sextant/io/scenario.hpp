#pragma once
#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "sextant/io/settings.hpp"

namespace sextant {

/// One scenario key: its dotted name, type, default (as YAML text), unit and meaning.
struct KeySpec {
  std::string key;
  enum Type { Real, Integer, Boolean, String, Choice } type;
  std::string default_value;
  std::string unit;
  std::string doc;
  double min = -1e308, max = 1e308;
  bool min_exclusive = false;
  std::vector<std::string> choices;
  SettingsField field{};  // the key's field in Settings
  // A String key's own rule: the reason a text is refused, or "" when it is valid.
  std::string (*check)(const std::string&) = nullptr;
};

/// The full list of scenario keys (`sextant config` prints them; the README's contract).
const std::vector<KeySpec>& scenario_schema();

/// A fully resolved scenario: every schema key has a value; `origin` says where it came
/// from ("default", "FILE:LINE", or "--set").
class Scenario {
 public:
  double real(const std::string& key) const;
  int64_t integer(const std::string& key) const;
  bool boolean(const std::string& key) const;
  const std::string& str(const std::string& key) const;
  const std::string& origin(const std::string& key) const;
  /// Sets a value from text, validated against the schema (used by --set and scans).
  void set(const std::string& key, const std::string& text, const std::string& origin);
  /// The same for the key of a field of settings() (set_field(&sc.settings().beam.particles,
  /// ...)): code names a key by its field, not by a string the schema may not have.
  void set_field(const void* field, const std::string& text, const std::string& origin) {
    set(key_of(field), text, origin);
  }
  /// Every key's value, typed (the same values as real(), integer(), ... give).
  const Settings& settings() const { return settings_; }
  /// The scenario of typed settings, every value validated against the schema as a
  /// --set would be (origin "settings" for the keys that differ from the default).
  static Scenario from_settings(const Settings& s);
  /// The key of a field of settings() (for messages: "FILE:LINE: key 'ring.cells' ...").
  const std::string& key_of(const void* field) const;
  /// Where that field's value came from, and its key: "FILE:LINE: key 'ring.cells'".
  std::string where(const void* field) const;
  /// Whether that field still has the schema's default (no file, --set or settings gave it).
  bool is_default(const void* field) const { return origin(key_of(field)) == "default"; }
  /// The resolved scenario as YAML; with comments, each key's unit and meaning.
  std::string to_yaml(bool with_comments) const;
  /// A file a key names, resolved: as given when absolute or without a scenario file,
  /// else relative to the scenario file's folder.
  std::string resolve(const std::string& file) const {
    return file.empty() || file[0] == '/' || source_dir.empty() ? file : source_dir + "/" + file;
  }
  std::string source_file;  // the scenario file, "" for the built-in default
  std::string source_dir;   // its folder (relative paths inside resolve from here)

 private:
  friend Scenario load_scenario_text(const std::optional<std::string>&, const std::string&,
                                     const std::vector<std::string>&, const std::string&);
  void store(const KeySpec& k);
  std::map<std::string, std::string> values_;
  std::map<std::string, std::string> origins_;
  Settings settings_;
};

/// The built-in default scenario with `sets` ("a.b.c=value") applied; or the file at
/// `path` (YAML), validated, then `sets`. Throws InputError naming file, line and key.
/// `sets_origin` names where the overrides came from in messages and in each key's origin
/// (the command line's "--set", Python's "set").
Scenario load_scenario(const std::string& path, const std::vector<std::string>& sets,
                       const std::string& sets_origin = "--set");

/// The same from a file's text (`path` names it in messages and gives the folder that
/// relative paths resolve from); no text is the built-in default.
Scenario load_scenario_text(const std::optional<std::string>& text, const std::string& path,
                            const std::vector<std::string>& sets, const std::string& sets_origin = "--set");

/// The closest schema key to a misspelt one ("" if none is close).
std::string did_you_mean(const std::string& key);
}  // namespace sextant
