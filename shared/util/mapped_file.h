#pragma once
// A regular file mapped read-only: loaders read large inputs through the page cache instead
// of copying them into memory of their own, so that a file of several GiB costs no more than
// the pages being read at the time (clean pages the kernel may drop, and release() drops).
//
// The file must not shrink while it is mapped (reading a page past its new end raises
// SIGBUS, as for every mapped reader).

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <span>
#include <string>

namespace tessera {

class MappedFile {
public:
    // Maps the whole of `path`, a regular file (openRegularFile's rules). On failure returns
    // nothing with `error` saying why. An empty file maps to an empty span.
    static std::optional<MappedFile> open(const std::filesystem::path& path, std::string& error);
    // Maps the first `size` bytes of `fd`, a regular file opened for reading (which the caller
    // still closes; the mapping does not need it).
    static std::optional<MappedFile> map(int fd, uint64_t size, std::string& error);

    MappedFile() = default;  // maps nothing
    MappedFile(MappedFile&& other) noexcept;
    MappedFile& operator=(MappedFile&& other) noexcept;
    MappedFile(const MappedFile&) = delete;
    MappedFile& operator=(const MappedFile&) = delete;
    ~MappedFile();

    std::span<const unsigned char> bytes() const { return {data_, size_}; }
    uint64_t size() const { return size_; }

    // Drops the pages read so far from this process (they stay in the file and come back on
    // the next read): keeps a long sequential read from holding the whole file resident.
    void release() const;
    // The same for the pages that hold `piece`, as far as it lies in this mapping (whole
    // pages: nothing is lost by dropping a page only partly in it; memory elsewhere is left be).
    void release(std::span<const std::byte> piece) const;

private:
    MappedFile(const unsigned char* data, size_t size) : data_(data), size_(size) {}
    const unsigned char* data_ = nullptr;
    size_t size_ = 0;
};

}  // namespace tessera
