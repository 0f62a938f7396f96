#pragma once
// A scratch directory that is removed when it goes out of scope, on every exit path.

#include <unistd.h>

#include <filesystem>
#include <string>

#include <fmt/format.h>

namespace tessera {

class TempDirectory {
public:
    // A fresh directory NAME-PID under the system's temporary directory.
    explicit TempDirectory(const std::string& name)
        : path_(std::filesystem::temp_directory_path() / fmt::format("{}-{}", name, getpid()))
    {
        std::filesystem::remove_all(path_);
        std::filesystem::create_directories(path_);
    }
    ~TempDirectory()
    {
        std::error_code ec;
        std::filesystem::remove_all(path_, ec);
    }
    TempDirectory(const TempDirectory&) = delete;
    TempDirectory& operator=(const TempDirectory&) = delete;
    const std::filesystem::path& path() const { return path_; }

private:
    std::filesystem::path path_;
};

}  // namespace tessera
