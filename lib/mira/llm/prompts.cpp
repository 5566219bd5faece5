#include "mira/llm/prompts.h"

#include <algorithm>

#include "mira/core/error.h"
#include "mira/core/fs.h"
#include "mira/core/hash.h"

namespace mira::llm {

PromptTemplate MakeTemplate(const std::string& name, const std::string& text) {
  PromptTemplate t;
  t.name = name;
  t.text = text;
  t.hash = core::Sha256Hex(text);
  for (size_t at = text.find("{{"); at != std::string::npos; at = text.find("{{", at + 2)) {
    const size_t end = text.find("}}", at + 2);
    if (end == std::string::npos) {
      throw core::RuntimeError(name + ": unclosed placeholder at offset " + std::to_string(at));
    }
    const std::string key = text.substr(at + 2, end - at - 2);
    if (key.empty() ||
        key.find_first_not_of("abcdefghijklmnopqrstuvwxyz_0123456789") != std::string::npos) {
      throw core::RuntimeError(name + ": bad placeholder '{{" + key + "}}' (lower-case names)");
    }
    if (std::find(t.placeholders.begin(), t.placeholders.end(), key) == t.placeholders.end()) {
      t.placeholders.push_back(key);
    }
  }
  return t;
}

PromptTemplate BuiltinTemplate(const std::string& env, const std::string& kind) {
  const std::string name = env + "." + kind + ".v1.txt";
  for (const EmbeddedPrompt& p : EmbeddedPrompts()) {
    if (name == p.name) return MakeTemplate(name, p.text);
  }
  throw core::ConfigError("no built-in " + kind + " prompt for env '" + env + "' (expected " +
                          name + " in prompts/)");
}

PromptTemplate LoadTemplate(const std::filesystem::path& path) {
  if (path.is_relative() && !path.has_parent_path()) {
    for (const EmbeddedPrompt& p : EmbeddedPrompts()) {
      if (path.string() == p.name) return MakeTemplate(p.name, p.text);
    }
  }
  return MakeTemplate(path.string(), core::ReadFile(path));
}

std::string Render(const PromptTemplate& t, const std::map<std::string, std::string>& values) {
  for (const auto& [key, value] : values) {
    if (std::find(t.placeholders.begin(), t.placeholders.end(), key) == t.placeholders.end()) {
      throw core::RuntimeError(t.name + ": has no placeholder {{" + key + "}}");
    }
  }
  std::string out;
  size_t from = 0;
  for (size_t at = t.text.find("{{"); at != std::string::npos; at = t.text.find("{{", from)) {
    const size_t end = t.text.find("}}", at + 2);
    const std::string key = t.text.substr(at + 2, end - at - 2);
    const auto it = values.find(key);
    if (it == values.end()) {
      throw core::RuntimeError(t.name + ": no value for placeholder {{" + key + "}}");
    }
    out += t.text.substr(from, at - from);
    out += it->second;
    from = end + 2;
  }
  out += t.text.substr(from);
  return out;
}

}  // namespace mira::llm
