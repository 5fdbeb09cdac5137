// SHA-256 of byte strings and files (FIPS 180-4), used for input hashes in provenance.
#pragma once

#include <cstdint>
#include <string>

namespace xparam {

/// Lower-case hex SHA-256 of `data`.
std::string sha256_hex(const std::string& data);
/// Lower-case hex SHA-256 of the file's bytes. Throws InvalidInputError if it cannot be read.
std::string sha256_file(const std::string& path);

}  // namespace xparam
