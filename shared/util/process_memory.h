#pragma once
// This process's memory as the kernel counts it (/proc/self/status), for progress lines and
// reports: what a step of a large job costs is its resident set, and the peak is what a
// machine must have.

#include <cstdint>
#include <string>

namespace tessera {

struct ProcessMemory {
    uint64_t resident_bytes = 0;       // VmRSS: now
    uint64_t peak_resident_bytes = 0;  // VmHWM: the most since the process began
    uint64_t anonymous_bytes = 0;      // RssAnon: of `resident`, memory of its own (not file or shared pages)
};

// Zeros where the system does not say (no /proc).
ProcessMemory processMemory();

// "resident 1.3 GiB (peak 1.9 GiB)".
std::string describeMemory(const ProcessMemory& memory);

}  // namespace tessera
