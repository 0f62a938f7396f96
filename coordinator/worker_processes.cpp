#include "worker_processes.h"

#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <thread>

#include <fmt/format.h>

namespace tessera {

bool WorkerExit::signaled() const { return WIFSIGNALED(status); }
int WorkerExit::exitCode() const { return WIFEXITED(status) ? WEXITSTATUS(status) : -1; }

std::string WorkerExit::describe() const
{
    if (WIFSIGNALED(status)) return fmt::format("was killed by signal {} ({})", WTERMSIG(status), strsignal(WTERMSIG(status)));
    return fmt::format("exited with code {}", WEXITSTATUS(status));
}

WorkerProcesses::~WorkerProcesses()
{
    killAll();
}

pid_t WorkerProcesses::start(const std::string& executable, const std::vector<std::string>& arguments, uint32_t rank,
                             uint32_t incarnation)
{
    if (access(executable.c_str(), X_OK) != 0)
        throw std::runtime_error(fmt::format("cannot run the worker executable {}: {}", executable, std::strerror(errno)));
    const pid_t parent = getpid();
    // Everything the child needs is prepared before the fork: after it only async-signal-safe
    // calls are allowed.
    std::vector<std::string> args{executable};
    args.insert(args.end(), arguments.begin(), arguments.end());
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);

    pid_t pid = fork();
    if (pid < 0) throw std::runtime_error(fmt::format("fork failed for worker {}: {}", rank, std::strerror(errno)));
    if (pid == 0) {
        prctl(PR_SET_PDEATHSIG, SIGKILL);
        if (getppid() != parent) _exit(127);  // the coordinator died before prctl
        execv(argv[0], argv.data());
        _exit(127);
    }
    processes_.push_back({rank, incarnation, pid});
    return pid;
}

WorkerProcesses::Process* WorkerProcesses::find(uint32_t rank, uint32_t incarnation)
{
    for (Process& p : processes_)
        if (p.rank == rank && p.incarnation == incarnation) return &p;
    return nullptr;
}

const WorkerProcesses::Process* WorkerProcesses::find(uint32_t rank, uint32_t incarnation) const
{
    return const_cast<WorkerProcesses*>(this)->find(rank, incarnation);
}

std::optional<WorkerExit> WorkerProcesses::pollExit()
{
    for (Process& p : processes_) {
        if (p.reaped) continue;
        int status = 0;
        pid_t r = waitpid(p.pid, &status, WNOHANG);
        if (r == p.pid) {
            p.reaped = true;
            return WorkerExit{p.rank, p.incarnation, p.pid, status};
        }
    }
    return std::nullopt;
}

bool WorkerProcesses::reaped(uint32_t rank, uint32_t incarnation) const
{
    const Process* p = find(rank, incarnation);
    return !p || p->reaped;
}

pid_t WorkerProcesses::pid(uint32_t rank, uint32_t incarnation) const
{
    const Process* p = find(rank, incarnation);
    return p ? p->pid : 0;
}

void WorkerProcesses::kill(uint32_t rank, uint32_t incarnation) noexcept
{
    if (Process* p = find(rank, incarnation); p && !p->reaped) ::kill(p->pid, SIGKILL);
}

std::optional<WorkerExit> WorkerProcesses::killAndReap(uint32_t rank, uint32_t incarnation) noexcept
{
    Process* p = find(rank, incarnation);
    if (!p || p->reaped) return std::nullopt;
    ::kill(p->pid, SIGKILL);
    int status = 0;
    while (waitpid(p->pid, &status, 0) < 0 && errno == EINTR) {
    }
    p->reaped = true;
    return WorkerExit{p->rank, p->incarnation, p->pid, status};
}

std::vector<WorkerExit> WorkerProcesses::waitAll(std::chrono::milliseconds timeout)
{
    auto deadline = std::chrono::steady_clock::now() + timeout;
    std::vector<WorkerExit> exits;
    auto running = [&] {
        for (const Process& p : processes_)
            if (!p.reaped) return true;
        return false;
    };
    while (running() && std::chrono::steady_clock::now() < deadline) {
        while (std::optional<WorkerExit> e = pollExit()) exits.push_back(*e);
        if (running()) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    for (const Process& p : processes_)
        if (!p.reaped)
            if (std::optional<WorkerExit> e = killAndReap(p.rank, p.incarnation)) exits.push_back(*e);
    return exits;
}

void WorkerProcesses::killAll() noexcept
{
    for (const Process& p : processes_)
        if (!p.reaped) killAndReap(p.rank, p.incarnation);
}

std::string executableDirectory()
{
    std::error_code ec;
    std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
    if (ec) throw std::runtime_error(fmt::format("cannot find the running executable: {}", ec.message()));
    return self.parent_path().string();
}

}  // namespace tessera
