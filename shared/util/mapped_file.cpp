#include "util/mapped_file.h"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <utility>

#include <fcntl.h>
#include <sys/mman.h>
#include <unistd.h>

#include "util/file.h"

namespace tessera {

std::optional<MappedFile> MappedFile::open(const std::filesystem::path& path, std::string& error)
{
    std::ifstream checked;
    uint64_t size = 0;
    if (!openRegularFile(path, checked, size, error)) return std::nullopt;
    int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
        error = std::strerror(errno);
        return std::nullopt;
    }
    std::optional<MappedFile> mapped = map(fd, size, error);
    ::close(fd);  // the mapping keeps the file
    return mapped;
}

std::optional<MappedFile> MappedFile::map(int fd, uint64_t size, std::string& error)
{
    if (size == 0) return MappedFile(nullptr, 0);
    if (size > SIZE_MAX) {
        error = "too large to map";
        return std::nullopt;
    }
    void* data = ::mmap(nullptr, size_t(size), PROT_READ, MAP_PRIVATE, fd, 0);
    if (data == MAP_FAILED) {
        error = std::string("cannot map: ") + std::strerror(errno);
        return std::nullopt;
    }
    // Loaders read accessors roughly in file order.
    static_cast<void>(::madvise(data, size_t(size), MADV_SEQUENTIAL));
    return MappedFile(static_cast<const unsigned char*>(data), size_t(size));
}

MappedFile::MappedFile(MappedFile&& other) noexcept
    : data_(std::exchange(other.data_, nullptr)), size_(std::exchange(other.size_, 0))
{
}

MappedFile& MappedFile::operator=(MappedFile&& other) noexcept
{
    std::swap(data_, other.data_);  // `other` unmaps what this held
    std::swap(size_, other.size_);
    return *this;
}

MappedFile::~MappedFile()
{
    if (data_) ::munmap(const_cast<unsigned char*>(data_), size_);
}

void MappedFile::release() const { release(std::as_bytes(bytes())); }

void MappedFile::release(std::span<const std::byte> piece) const
{
    // Compared as addresses: the piece may come from anywhere.
    const auto first = reinterpret_cast<uintptr_t>(data_), at = reinterpret_cast<uintptr_t>(piece.data());
    if (!data_ || at < first || at >= first + size_) return;
    const uint64_t offset = at - first;
    const auto page = uint64_t(::sysconf(_SC_PAGESIZE));
    uint64_t begin = offset / page * page;
    uint64_t end = offset + std::min<uint64_t>(piece.size(), size_ - offset);
    // A private mapping never written to: dropping its pages loses nothing. The mapping
    // starts on a page; its last page may run past the file's end, which madvise allows.
    if (end > begin) static_cast<void>(::madvise(const_cast<unsigned char*>(data_) + begin, size_t(end - begin), MADV_DONTNEED));
}

}  // namespace tessera
