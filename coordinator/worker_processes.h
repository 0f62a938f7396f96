#pragma once
// The coordinator's worker processes: started with fork + exec (no Vulkan or thread state
// crosses the fork), one incarnation at a time per rank, watched for exits, and always reaped.
// A process declared dead may still run for a while (it was stopped, or is in the kernel);
// it is tracked until reaped, so that its memory slots are reused only after it is gone.

#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace tessera {

struct WorkerExit {
    uint32_t rank = 0;
    uint32_t incarnation = 0;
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

    // Starts `executable` with `arguments` as incarnation `incarnation` of `rank`. The child
    // dies with the coordinator (PR_SET_PDEATHSIG), so a killed coordinator leaves no orphan.
    pid_t start(const std::string& executable, const std::vector<std::string>& arguments, uint32_t rank, uint32_t incarnation);

    // Reaps without blocking; returns the next process found to have exited, if any.
    std::optional<WorkerExit> pollExit();

    // Whether that incarnation's process has been reaped (true for one never started).
    bool reaped(uint32_t rank, uint32_t incarnation) const;
    pid_t pid(uint32_t rank, uint32_t incarnation) const;  // 0 when there is none
    // SIGKILL to one process (stopped ones die too); reaping follows through pollExit.
    void kill(uint32_t rank, uint32_t incarnation) noexcept;
    // Kills it and waits until it is reaped; returns its exit.
    std::optional<WorkerExit> killAndReap(uint32_t rank, uint32_t incarnation) noexcept;

    // Waits up to `timeout` for every process to exit; then kills what is left. Returns the
    // exits reaped meanwhile.
    std::vector<WorkerExit> waitAll(std::chrono::milliseconds timeout);
    void killAll() noexcept;

private:
    struct Process {
        uint32_t rank, incarnation;
        pid_t pid;
        bool reaped = false;
    };
    Process* find(uint32_t rank, uint32_t incarnation);
    const Process* find(uint32_t rank, uint32_t incarnation) const;

    std::vector<Process> processes_;
};

// The directory of the running executable (from /proc/self/exe), where tessera-worker lives.
std::string executableDirectory();

}  // namespace tessera
