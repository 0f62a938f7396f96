#pragma once
// Opening input files safely: every loader reads through this.

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

namespace tessera {

// Opens `path` for binary reading and gives its size. Only regular files are opened, never
// FIFOs or devices, which could block or never end. On failure returns false with `error`
// saying why ("is a directory", "is not a regular file", the system's message).
bool openRegularFile(const std::filesystem::path& path, std::ifstream& in, uint64_t& size, std::string& error);

// The whole of a small text file (a wall, a camera path, a study). Throws InputError naming the
// path: "PATH: cannot read file: why", or "PATH: N bytes is too large for a `what` (at most M)".
std::string readSmallFile(const std::filesystem::path& path, uint64_t max_bytes, std::string_view what);

}  // namespace tessera
