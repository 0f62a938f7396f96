#include "util/process_usage.h"

#include <fcntl.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>

namespace tessera {

namespace {

double milliseconds(const timeval& t) { return double(t.tv_sec) * 1e3 + double(t.tv_usec) / 1e3; }

}  // namespace

UsageProbe::UsageProbe() : statm_(::open("/proc/self/statm", O_RDONLY | O_CLOEXEC))
{
    long page = sysconf(_SC_PAGESIZE);
    if (page > 0) page_bytes_ = uint64_t(page);
}

UsageProbe::~UsageProbe()
{
    if (statm_ >= 0) ::close(statm_);
}

ProcessUsage UsageProbe::sample() const
{
    ProcessUsage usage;
    rusage r {};
    if (getrusage(RUSAGE_SELF, &r) == 0) {
        usage.user_ms = milliseconds(r.ru_utime);
        usage.system_ms = milliseconds(r.ru_stime);
        usage.peak_resident_bytes = uint64_t(r.ru_maxrss) << 10;  // KiB on Linux; the kernel updates it lazily
    }
    // statm: "size resident shared ..." in pages.
    char text[128];
    ssize_t n = statm_ >= 0 ? pread(statm_, text, sizeof text - 1, 0) : -1;
    if (n > 0) {
        text[n] = '\0';
        char* end = nullptr;
        std::strtoull(text, &end, 10);
        uint64_t resident = std::strtoull(end, nullptr, 10);
        usage.resident_bytes = resident * page_bytes_;
    }
    usage.peak_resident_bytes = std::max(usage.peak_resident_bytes, usage.resident_bytes);
    return usage;
}

}  // namespace tessera
