#pragma once
// Named POSIX shared-memory segments (/dev/shm/NAME), the memory the transport lives in.
//
// Lifetime is the coordinator's job: it creates every segment (uniqueSegmentName), holds the
// names in a SegmentOwner and removes them when the run ends, normally or after SIGINT (it
// handles the signal itself and unwinds). Workers only open segments, never remove them.
// A crashed coordinator leaves its names behind; removeStaleSegments() at start-up removes
// those whose creating process is gone.

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include <boost/interprocess/mapped_region.hpp>

#include "transport/transport_error.h"

namespace tessera {

// One mapping of a named segment. Destruction unmaps it; the name stays until remove().
class SharedSegment {
public:
    enum class Access { ReadOnly, ReadWrite };

    // Creates segment `name` of `bytes` (> 0) bytes, reserves its memory and touches every
    // page once, so that no page faults happen later (see docs/machine.md) and a full /dev/shm
    // fails here rather than as SIGBUS mid-frame. Throws TransportError if the name exists.
    static SharedSegment create(const std::string& name, size_t bytes);
    // Maps an existing segment whole; its pages are mapped up front too. Throws
    // TransportError naming the segment if it does not exist or cannot be mapped.
    static SharedSegment open(const std::string& name, Access access);
    // Removes the name (mappings stay valid until unmapped); no error if it is gone.
    static void remove(const std::string& name) noexcept;

    SharedSegment(SharedSegment&&) noexcept = default;
    SharedSegment& operator=(SharedSegment&&) noexcept = default;
    SharedSegment(const SharedSegment&) = delete;
    SharedSegment& operator=(const SharedSegment&) = delete;
    ~SharedSegment() = default;

    // Page-aligned start of the mapping; writing through a ReadOnly mapping faults.
    void* data() { return region_.get_address(); }
    const void* data() const { return region_.get_address(); }
    size_t size() const { return region_.get_size(); }
    const std::string& name() const { return name_; }

private:
    SharedSegment(std::string name, boost::interprocess::mapped_region region)
        : name_(std::move(name)), region_(std::move(region)) {}

    std::string name_;
    boost::interprocess::mapped_region region_;
};

// "tessera-<pid>-<role>-<8 random hex digits>": the pid lets removeStaleSegments() tell
// whose it is, the random part keeps runs of one process apart. role: no '/', not empty.
std::string uniqueSegmentName(std::string_view role);

// Removes the segments it holds when destroyed (the coordinator's side of the lifetime).
class SegmentOwner {
public:
    SegmentOwner() = default;
    SegmentOwner(SegmentOwner&& other) noexcept : names_(std::move(other.names_)) { other.names_.clear(); }
    SegmentOwner& operator=(SegmentOwner&& other) noexcept;
    SegmentOwner(const SegmentOwner&) = delete;
    SegmentOwner& operator=(const SegmentOwner&) = delete;
    ~SegmentOwner() { removeAll(); }

    // Creates a segment (SharedSegment::create) and takes charge of its name.
    SharedSegment create(const std::string& name, size_t bytes);
    // Takes charge of a name created elsewhere.
    void adopt(std::string name) { names_.push_back(std::move(name)); }
    // Removes every held segment now; the owner is empty afterwards.
    void removeAll() noexcept;
    const std::vector<std::string>& names() const { return names_; }

private:
    std::vector<std::string> names_;
};

// Removes /dev/shm segments named "tessera-<pid>-..." whose process no longer exists
// (kill(pid, 0) fails with ESRCH), logging a warning for each; returns how many it removed.
// Segments of live processes, of other users' processes and other names are left alone.
size_t removeStaleSegments();

}  // namespace tessera
