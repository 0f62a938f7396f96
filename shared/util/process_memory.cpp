#include "util/process_memory.h"

#include <fstream>
#include <sstream>

#include <fmt/format.h>

namespace tessera {

ProcessMemory processMemory()
{
    ProcessMemory memory;
    std::ifstream status("/proc/self/status");
    std::string line;
    while (std::getline(status, line)) {
        std::istringstream fields(line);
        std::string key;
        uint64_t kib = 0;
        if (!(fields >> key >> kib)) continue;
        if (key == "VmRSS:") memory.resident_bytes = kib << 10;
        else if (key == "VmHWM:") memory.peak_resident_bytes = kib << 10;
        else if (key == "RssAnon:") memory.anonymous_bytes = kib << 10;
    }
    return memory;
}

std::string describeMemory(const ProcessMemory& memory)
{
    constexpr double kGiB = double(1 << 30);
    return fmt::format("resident {:.2f} GiB (peak {:.2f} GiB)", double(memory.resident_bytes) / kGiB,
                       double(memory.peak_resident_bytes) / kGiB);
}

}  // namespace tessera
