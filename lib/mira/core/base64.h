// Base64 (RFC 4648, standard alphabet) for binary payloads stored in JSON, e.g. golden RGB frames.
#pragma once

#include <cstdint>
#include <string_view>
#include <vector>

namespace mira::core {

// Decodes padded standard base64 (A-Z a-z 0-9 + /, '=' padding); throws RuntimeError otherwise.
std::vector<uint8_t> DecodeBase64(std::string_view text);

}  // namespace mira::core
