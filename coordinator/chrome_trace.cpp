#include "chrome_trace.h"

#include <cstdio>
#include <fstream>

#include <fmt/format.h>

#include "util/error.h"
#include "wall_run.h"

namespace tessera {

namespace {

constexpr int kFrameLoopTid = 1, kDeviceTid = 2;

std::string jsonString(std::string_view text)
{
    std::string out = "\"";
    for (char c : text) {
        if (c == '"' || c == '\\') {
            out += '\\';
            out += c;
        } else if (static_cast<unsigned char>(c) < 0x20) {
            out += fmt::format("\\u{:04x}", unsigned(static_cast<unsigned char>(c)));
        } else {
            out += c;
        }
    }
    return out + "\"";
}

// Microseconds from the trace's origin, to the nanosecond.
std::string micros(int64_t ns, int64_t origin_ns) { return fmt::format("{:.3f}", double(ns - origin_ns) / 1e3); }

}  // namespace

uint64_t RunTrace::dropped() const
{
    uint64_t n = 0;
    for (const TracedProcess& p : processes) n += p.dropped;
    return n;
}

void writeChromeTrace(const std::filesystem::path& file, const RunTrace& trace, const std::vector<FaultRecord>& faults)
{
    std::ofstream out(file);
    if (!out) failInput("--trace {}: cannot be written", file.string());
    out << "{\"displayTimeUnit\":\"ms\",\"traceEvents\":[\n";
    bool first = true;
    auto emit = [&](const std::string& event) {
        out << (first ? "" : ",\n") << event;
        first = false;
    };
    int coordinator_pid = 0;
    for (const TracedProcess& p : trace.processes) {
        if (p.sort_index == 0) coordinator_pid = p.pid;
        emit(fmt::format(R"j({{"ph":"M","pid":{},"name":"process_name","args":{{"name":{}}}}})j", p.pid, jsonString(p.name)));
        emit(fmt::format(R"j({{"ph":"M","pid":{},"name":"process_sort_index","args":{{"sort_index":{}}}}})j", p.pid, p.sort_index));
        emit(fmt::format(R"j({{"ph":"M","pid":{},"tid":{},"name":"thread_name","args":{{"name":"frame loop"}}}})j", p.pid, kFrameLoopTid));
        bool device = false;
        for (const TraceEvent& e : p.events) device |= e.track == uint32_t(TraceTrack::Device);
        if (device)
            emit(fmt::format(R"j({{"ph":"M","pid":{},"tid":{},"name":"thread_name","args":{{"name":"device (timestamps)"}}}})j", p.pid,
                             kDeviceTid));
        for (const TraceEvent& e : p.events) {
            const bool select = e.step == uint32_t(TraceStep::CoordinatorSelect);
            emit(fmt::format(R"j({{"ph":"X","pid":{},"tid":{},"name":{},"ts":{},"dur":{:.3f},"args":{{"{}":{}}}}})j", p.pid,
                             e.track == uint32_t(TraceTrack::Device) ? kDeviceTid : kFrameLoopTid,
                             jsonString(traceStepName(TraceStep(e.step))), micros(e.begin_ns, trace.origin_ns),
                             double(e.end_ns - e.begin_ns) / 1e3, select ? "selects frame" : "frame", e.frame));
        }
    }
    for (const FaultRecord& f : faults)
        emit(fmt::format(R"j({{"ph":"i","s":"g","pid":{},"tid":{},"name":{},"ts":{},"args":{{"frame":{},"worker":{},"pid":{}}}}})j",
                         coordinator_pid, kFrameLoopTid, jsonString(fmt::format("worker {} {}", f.worker, f.what)),
                         micros(f.detected_ns, trace.origin_ns), f.frame, f.worker, f.pid));
    out << "\n],\"otherData\":{\"dropped events\":" << trace.dropped() << "}}\n";
    out.flush();
    if (!out) failInput("--trace {}: write failed", file.string());
}

}  // namespace tessera
