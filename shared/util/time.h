#pragma once
// Elapsed time on the steady clock, the one clock every step's measurement uses.

#include <chrono>
#include <cstdint>

namespace tessera {

using SteadyClock = std::chrono::steady_clock;

inline double msSince(SteadyClock::time_point start)
{
    return std::chrono::duration<double, std::milli>(SteadyClock::now() - start).count();
}

inline double secondsSince(SteadyClock::time_point start)
{
    return std::chrono::duration<double>(SteadyClock::now() - start).count();
}

// The steady clock in nanoseconds. On Linux it is CLOCK_MONOTONIC, one clock for every process
// of the machine: the coordinator and its workers can place each other's steps on one timeline.
inline int64_t steadyNs()
{
    return std::chrono::duration_cast<std::chrono::nanoseconds>(SteadyClock::now().time_since_epoch()).count();
}

// Milliseconds since the Unix epoch: timestamps that other processes and scripts can compare.
inline int64_t unixMs()
{
    return std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}

}  // namespace tessera
