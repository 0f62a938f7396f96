#pragma once
// The coordinator's worker processes: started with fork + exec (no Vulkan or thread state
// crosses the fork), watched for unexpected exits, and always reaped.

#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace tessera {

struct WorkerExit {
    uint32_t rank = 0;
    pid_t pid = 0;
    int status = 0;  // as from waitpid
    bool signaled() const;
    int exitCode() const;   // -1 when killed by a signal
    std::string describe() const;  // "exited with code 1" / "was killed by signal 9 (Killed)"
};

class WorkerProcesses {
public:
    WorkerProcesses() = default;
    ~WorkerProcesses();  // kills and reaps whatever still runs
    WorkerProcesses(const WorkerProcesses&) = delete;
    WorkerProcesses& operator=(const WorkerProcesses&) = delete;

    // Starts `executable` with `arguments[rank]` for each rank. The children die with the
    // coordinator (PR_SET_PDEATHSIG), so a killed coordinator leaves no orphan rendering.
    void start(const std::string& executable, const std::vector<std::vector<std::string>>& arguments);

    // Reaps without blocking; returns the first worker found to have exited since the last
    // call, if any.
    std::optional<WorkerExit> pollExit();

    // Waits up to `timeout` for every worker to exit; then kills what is left. Returns every
    // worker's exit, in rank order.
    std::vector<WorkerExit> waitAll(std::chrono::milliseconds timeout);

    void killAll() noexcept;
    pid_t pid(uint32_t rank) const { return pids_[rank]; }
    size_t size() const { return pids_.size(); }

private:
    std::vector<pid_t> pids_;
    std::vector<std::optional<WorkerExit>> exits_;
};

// The directory of the running executable (from /proc/self/exe), where tessera-worker lives.
std::string executableDirectory();

}  // namespace tessera
