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

void WorkerProcesses::start(const std::string& executable, const std::vector<std::vector<std::string>>& arguments)
{
    if (access(executable.c_str(), X_OK) != 0)
        throw std::runtime_error(fmt::format("cannot run the worker executable {}: {}", executable, std::strerror(errno)));
    const pid_t parent = getpid();
    for (uint32_t rank = 0; rank < arguments.size(); ++rank) {
        // Everything the child needs is prepared before the fork: after it only
        // async-signal-safe calls are allowed.
        std::vector<std::string> args{executable};
        args.insert(args.end(), arguments[rank].begin(), arguments[rank].end());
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
        pids_.push_back(pid);
        exits_.emplace_back();
    }
}

std::optional<WorkerExit> WorkerProcesses::pollExit()
{
    for (uint32_t rank = 0; rank < pids_.size(); ++rank) {
        if (exits_[rank]) continue;
        int status = 0;
        pid_t r = waitpid(pids_[rank], &status, WNOHANG);
        if (r == pids_[rank]) {
            exits_[rank] = WorkerExit{rank, pids_[rank], status};
            return exits_[rank];
        }
    }
    return std::nullopt;
}

std::vector<WorkerExit> WorkerProcesses::waitAll(std::chrono::milliseconds timeout)
{
    auto deadline = std::chrono::steady_clock::now() + timeout;
    auto running = [&] {
        for (const auto& e : exits_)
            if (!e) return true;
        return false;
    };
    while (running() && std::chrono::steady_clock::now() < deadline) {
        while (pollExit()) {
        }
        if (running()) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    killAll();
    std::vector<WorkerExit> out;
    for (const auto& e : exits_) out.push_back(*e);
    return out;
}

void WorkerProcesses::killAll() noexcept
{
    for (uint32_t rank = 0; rank < pids_.size(); ++rank) {
        if (exits_[rank]) continue;
        kill(pids_[rank], SIGKILL);
        int status = 0;
        while (waitpid(pids_[rank], &status, 0) < 0 && errno == EINTR) {
        }
        exits_[rank] = WorkerExit{rank, pids_[rank], status};
    }
}

std::string executableDirectory()
{
    std::error_code ec;
    std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
    if (ec) throw std::runtime_error(fmt::format("cannot find the running executable: {}", ec.message()));
    return self.parent_path().string();
}

}  // namespace tessera
