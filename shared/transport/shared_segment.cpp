#include "transport/shared_segment.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cassert>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <filesystem>
#include <random>

#include <boost/interprocess/shared_memory_object.hpp>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

namespace tessera {

namespace bip = boost::interprocess;

namespace {

constexpr std::string_view kPrefix = "tessera-";

[[noreturn]] void fail(const std::string& name, std::string_view what, int error)
{
    throw TransportError(fmt::format("shared-memory segment {}: cannot {}: {}", name, what, std::strerror(error)));
}

void checkName(const std::string& name)
{
    // shm_open wants one path component; NAME_MAX bounds it.
    if (name.empty() || name.size() > 250 || name.find('/') != std::string::npos)
        throw TransportError(fmt::format("shared-memory segment '{}': bad name (1-250 characters, no '/')", name));
}

// The pid in "tessera-<pid>-...", or 0 when the name is not ours.
pid_t ownerPid(std::string_view name)
{
    if (!name.starts_with(kPrefix)) return 0;
    name.remove_prefix(kPrefix.size());
    size_t dash = name.find('-');
    if (dash == 0 || dash == std::string_view::npos) return 0;
    pid_t pid = 0;
    auto [end, ec] = std::from_chars(name.data(), name.data() + dash, pid);
    if (ec != std::errc() || end != name.data() + dash || pid <= 0) return 0;
    return pid;
}

}  // namespace

SharedSegment SharedSegment::create(const std::string& name, size_t bytes)
{
    checkName(name);
    if (bytes == 0) throw TransportError(fmt::format("shared-memory segment {}: cannot create with size 0", name));
    bip::shared_memory_object shm;
    try {
        shm = bip::shared_memory_object(bip::create_only, name.c_str(), bip::read_write);
    } catch (const bip::interprocess_exception& e) {
        fail(name, "create", e.get_native_error());
    }
    try {
        shm.truncate(bip::offset_t(bytes));
        // Reserve the memory now: tmpfs is sparse, and a page that cannot be allocated later
        // would arrive as SIGBUS on first touch instead of an error here.
        int error = posix_fallocate(shm.get_mapping_handle().handle, 0, off_t(bytes));
        if (error != 0) fail(name, fmt::format("reserve {} bytes", bytes), error);
        bip::mapped_region region(shm, bip::read_write, 0, bytes, nullptr, MAP_POPULATE);
        // MAP_POPULATE already mapped the pages; one write a page makes sure of it, so the
        // first frame does not pay ~12 us a page (docs/machine.md).
        auto* bytes_ptr = static_cast<volatile std::byte*>(region.get_address());
        size_t page = size_t(sysconf(_SC_PAGESIZE));
        for (size_t offset = 0; offset < bytes; offset += page) bytes_ptr[offset] = std::byte{0};
        return SharedSegment(name, std::move(region));
    } catch (const bip::interprocess_exception& e) {
        bip::shared_memory_object::remove(name.c_str());
        fail(name, "size or map", e.get_native_error());
    } catch (...) {
        bip::shared_memory_object::remove(name.c_str());
        throw;
    }
}

SharedSegment SharedSegment::open(const std::string& name, Access access)
{
    checkName(name);
    bip::mode_t mode = access == Access::ReadOnly ? bip::read_only : bip::read_write;
    try {
        bip::shared_memory_object shm(bip::open_only, name.c_str(), mode);
        bip::offset_t size = 0;
        if (!shm.get_size(size) || size <= 0) fail(name, "map (size 0)", EINVAL);
        // The fd closes when `shm` goes; the mapping stays.
        bip::mapped_region region(shm, mode, 0, size_t(size), nullptr, MAP_POPULATE);
        return SharedSegment(name, std::move(region));
    } catch (const bip::interprocess_exception& e) {
        fail(name, "open", e.get_native_error());
    }
}

void SharedSegment::remove(const std::string& name) noexcept
{
    bip::shared_memory_object::remove(name.c_str());
}

std::string uniqueSegmentName(std::string_view role)
{
    assert(!role.empty() && role.find('/') == std::string_view::npos);
    std::random_device device;
    uint32_t random = std::uniform_int_distribution<uint32_t>()(device);
    return fmt::format("{}{}-{}-{:08x}", kPrefix, getpid(), role, random);
}

SegmentOwner& SegmentOwner::operator=(SegmentOwner&& other) noexcept
{
    if (this != &other) {
        removeAll();
        names_ = std::move(other.names_);
        other.names_.clear();
    }
    return *this;
}

SharedSegment SegmentOwner::create(const std::string& name, size_t bytes)
{
    SharedSegment segment = SharedSegment::create(name, bytes);
    names_.push_back(name);
    return segment;
}

void SegmentOwner::removeAll() noexcept
{
    for (const std::string& name : names_) SharedSegment::remove(name);
    names_.clear();
}

size_t removeStaleSegments()
{
    std::error_code ec;
    std::filesystem::directory_iterator it("/dev/shm", ec), end;
    if (ec) {
        spdlog::warn("cannot scan /dev/shm for stale segments: {}", ec.message());
        return 0;
    }
    size_t removed = 0;
    for (; it != end; it.increment(ec)) {
        if (ec) break;
        std::string name = it->path().filename().string();
        pid_t pid = ownerPid(name);
        // EPERM means alive but someone else's: leave it.
        if (pid == 0 || kill(pid, 0) == 0 || errno != ESRCH) continue;
        if (bip::shared_memory_object::remove(name.c_str())) {
            spdlog::warn("removed stale shared-memory segment {} left by process {}", name, pid);
            ++removed;
        }
    }
    return removed;
}

}  // namespace tessera
