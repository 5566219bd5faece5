// Prompt templates: plain text with named placeholders ({{level}}, {{views}}, ...), versioned in
// their file names (<env>.<offline|online>.v<N>.txt). The files in prompts/ are compiled in; a
// config may name another file. A template's hash is part of every cache key.
#pragma once

#include <filesystem>
#include <map>
#include <string>
#include <vector>

namespace mira::llm {

// A template file compiled into the binary.
struct EmbeddedPrompt {
  const char* name;  // file name, e.g. "doorkey.offline.v1.txt"
  const char* text;
};
// Every file of prompts/ (generated at build time).
const std::vector<EmbeddedPrompt>& EmbeddedPrompts();

struct PromptTemplate {
  std::string name;  // file name (or path) it came from
  std::string text;
  std::string hash;                       // SHA-256 of the text
  std::vector<std::string> placeholders;  // names, in order of first use
};

// Parses template text; throws core::RuntimeError naming `name` on an unclosed or badly named
// placeholder.
PromptTemplate MakeTemplate(const std::string& name, const std::string& text);
// The compiled-in template "<env>.<kind>.v1.txt" (kind "offline" or "online"); throws
// core::ConfigError when there is none.
PromptTemplate BuiltinTemplate(const std::string& env, const std::string& kind);
// A template file; a bare file name is first looked up among the compiled-in ones.
PromptTemplate LoadTemplate(const std::filesystem::path& path);

// Fills every placeholder; throws core::RuntimeError naming the template and the placeholder
// when a value is missing or a value is given for no placeholder.
std::string Render(const PromptTemplate& t, const std::map<std::string, std::string>& values);

}  // namespace mira::llm
