// SHA-256 (OpenSSL) for config hashes and cache keys.
#pragma once

#include <string>
#include <string_view>

namespace mira::core {

// Lower-case hex SHA-256 of `data`.
std::string Sha256Hex(std::string_view data);

}  // namespace mira::core
