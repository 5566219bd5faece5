#include "mira/core/base64.h"

#include <array>
#include <string>

#include "mira/core/error.h"

namespace mira::core {
namespace {

constexpr int8_t kInvalid = -1;

// Sextet value of every byte, kInvalid outside the alphabet ('=' included: handled separately).
constexpr std::array<int8_t, 256> MakeDecodeTable() {
  std::array<int8_t, 256> table{};
  table.fill(kInvalid);
  constexpr std::string_view kAlphabet =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  for (size_t i = 0; i < kAlphabet.size(); ++i) {
    table[static_cast<uint8_t>(kAlphabet[i])] = static_cast<int8_t>(i);
  }
  return table;
}

constexpr std::array<int8_t, 256> kDecodeTable = MakeDecodeTable();

[[noreturn]] void Fail(const std::string& why, size_t offset) {
  throw RuntimeError("invalid base64: " + why + " at offset " + std::to_string(offset));
}

}  // namespace

std::vector<uint8_t> DecodeBase64(std::string_view text) {
  if (text.size() % 4 != 0) Fail("length is not a multiple of 4", text.size());
  size_t padding = 0;
  if (!text.empty() && text.back() == '=') padding = text[text.size() - 2] == '=' ? 2 : 1;

  std::vector<uint8_t> out;
  out.reserve(text.size() / 4 * 3 - padding);
  for (size_t i = 0; i < text.size(); i += 4) {
    const bool last = i + 4 == text.size();
    const size_t data_chars = last ? 4 - padding : 4;
    uint32_t group = 0;
    for (size_t k = 0; k < 4; ++k) {
      int8_t value = 0;
      if (k < data_chars) {
        value = kDecodeTable[static_cast<uint8_t>(text[i + k])];
        if (value == kInvalid) Fail("unexpected character", i + k);
      }
      group = (group << 6) | static_cast<uint32_t>(value);
    }
    out.push_back(static_cast<uint8_t>(group >> 16));
    if (data_chars > 2) out.push_back(static_cast<uint8_t>(group >> 8));
    if (data_chars > 3) out.push_back(static_cast<uint8_t>(group));
    // Canonical encodings leave the bits below the last decoded byte zero; anything else is
    // corrupt data rather than a different value.
    const uint32_t unused_bits = data_chars == 2 ? 0xFFFFu : data_chars == 3 ? 0xFFu : 0u;
    if ((group & unused_bits) != 0) Fail("non-zero padding bits", i);
  }
  return out;
}

}  // namespace mira::core
