#pragma once
// What this process has used so far, read cheaply enough to sample every frame: CPU time (all
// its threads, the driver's included) and resident memory. Sampling allocates nothing and
// opens no file: /proc/self/statm is opened once, when the probe is made.

#include <cstdint>

namespace tessera {

struct ProcessUsage {
    double user_ms = 0.0;              // CPU time in user mode since the process began
    double system_ms = 0.0;            // and in the kernel
    uint64_t resident_bytes = 0;       // resident set now (0 where /proc is missing)
    uint64_t peak_resident_bytes = 0;  // the most it has been
};

class UsageProbe {
public:
    UsageProbe();
    ~UsageProbe();
    UsageProbe(const UsageProbe&) = delete;
    UsageProbe& operator=(const UsageProbe&) = delete;

    ProcessUsage sample() const;

private:
    int statm_ = -1;
    uint64_t page_bytes_ = 4096;
};

}  // namespace tessera
