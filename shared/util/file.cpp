#include "util/file.h"

#include <cerrno>
#include <cstring>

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

}  // namespace tessera
