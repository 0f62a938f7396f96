#include "util/file.h"

#include <cerrno>
#include <cstring>

#include <fmt/format.h>

#include "util/error.h"

namespace tessera {

bool openRegularFile(const std::filesystem::path& path, std::ifstream& in, uint64_t& size, std::string& error)
{
    std::error_code ec;
    std::filesystem::file_status status = std::filesystem::status(path, ec);
    if (ec) {
        error = ec.message();
        return false;
    }
    if (std::filesystem::is_directory(status)) {
        error = "is a directory";
        return false;
    }
    if (!std::filesystem::is_regular_file(status)) {
        error = "is not a regular file";
        return false;
    }
    size = std::filesystem::file_size(path, ec);
    if (ec) {
        error = ec.message();
        return false;
    }
    in.open(path, std::ios::binary);
    if (!in) {
        error = std::strerror(errno);
        return false;
    }
    return true;
}

std::string readSmallFile(const std::filesystem::path& path, uint64_t max_bytes, std::string_view what)
{
    std::ifstream in;
    uint64_t size = 0;
    std::string error;
    if (!openRegularFile(path, in, size, error)) failInput("{}: cannot read file: {}", path.string(), error);
    if (size > max_bytes) failInput("{}: {} bytes is too large for a {} (at most {})", path.string(), size, what, max_bytes);
    std::string text(size_t(size), '\0');
    in.read(text.data(), std::streamsize(text.size()));
    if (uint64_t(in.gcount()) != size) failInput("{}: cannot read file: read error", path.string());
    return text;
}

}  // namespace tessera
