#pragma once
// --trace FILE.json: a run's timeline in the Chrome trace event format, which Perfetto
// (ui.perfetto.dev) and chrome://tracing open. One process per OS process: the coordinator,
// then each worker process ("worker 1 (llvmpipe ...)"; a restarted worker is a process of its
// own). Each has a "frame loop" track of complete events ("ph": "X"), the steps nested in
// their frame, and a worker's device work, placed from its timestamps, is on a track of its
// own. Every event carries its frame in "args"; faults are global instant events.

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "wall/trace_segment.h"

namespace tessera {

struct FaultRecord;

// One process's events as the coordinator collected them.
struct TracedProcess {
    int pid = 0;
    std::string name;  // "coordinator", "worker 1 (llvmpipe (LLVM 15.0.6, 256 bits))"
    uint32_t sort_index = 0;
    std::vector<TraceEvent> events;
    uint64_t dropped = 0;  // events that did not fit its buffer
};

struct RunTrace {
    int64_t origin_ns = 0;  // the steady clock at time 0 of the file: the run's start
    std::vector<TracedProcess> processes;
    uint64_t dropped() const;
};

// Writes the trace; throws InputError naming the file when it cannot be written.
void writeChromeTrace(const std::filesystem::path& file, const RunTrace& trace, const std::vector<FaultRecord>& faults);

}  // namespace tessera
