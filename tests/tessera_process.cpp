#include "tessera_process.h"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <atomic>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <thread>

#include <gtest/gtest.h>

namespace tessera {

std::string slurp(const std::filesystem::path& path)
{
    std::ifstream in(path);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::filesystem::path freshTempDir(const std::string& name)
{
    auto dir = std::filesystem::temp_directory_path() / ("tessera-test-" + std::to_string(getpid()) + "-" + name);
    std::filesystem::remove_all(dir);
    std::filesystem::create_directories(dir);
    return dir;
}

ScopedTempDir::~ScopedTempDir()
{
    std::error_code ec;
    if (::testing::Test::HasFailure())
        std::fprintf(stderr, "kept %s for inspection\n", path_.c_str());
    else
        std::filesystem::remove_all(path_, ec);
}

TesseraProcess::TesseraProcess(const std::vector<std::string>& args, const std::vector<std::string>& environment,
                               const std::string& executable)
{
    static std::atomic<int> counter{0};
    auto dir = freshTempDir("process-" + std::to_string(counter++));
    out_path_ = dir / "out.txt";
    err_path_ = dir / "err.txt";
    std::string exe = executable.empty() ? std::string(TESSERA_EXECUTABLE) : executable;
    std::vector<std::string> copy = args;
    std::vector<char*> argv{exe.data()};
    for (auto& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    std::vector<std::string> env_copy = environment;
    pid_ = fork();
    if (pid_ == 0) {
        for (std::string& e : env_copy) putenv(e.data());
        if (!std::freopen(out_path_.c_str(), "w", stdout) || !std::freopen(err_path_.c_str(), "w", stderr)) _exit(127);
        execv(exe.c_str(), argv.data());
        _exit(127);
    }
}

TesseraProcess::~TesseraProcess()
{
    if (pid_ > 0) {
        kill(pid_, SIGKILL);
        waitpid(pid_, nullptr, 0);
    }
    std::error_code ec;
    std::filesystem::remove_all(out_path_.parent_path(), ec);
}

std::string TesseraProcess::err() const { return slurp(err_path_); }

ProcessResult TesseraProcess::wait(std::chrono::milliseconds timeout)
{
    ProcessResult run;
    auto deadline = std::chrono::steady_clock::now() + timeout;
    int status = 0;
    pid_t done = 0;
    while ((done = waitpid(pid_, &status, WNOHANG)) == 0 && std::chrono::steady_clock::now() < deadline)
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    if (done == pid_) {
        run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
        pid_ = -1;
    } else {
        ADD_FAILURE() << "tessera (pid " << pid_ << ") still running after " << timeout.count() << " ms";
        kill(pid_, SIGKILL);
        waitpid(pid_, nullptr, 0);
        pid_ = -1;
    }
    run.out = slurp(out_path_);
    run.err = slurp(err_path_);
    return run;
}

ProcessResult runTessera(const std::vector<std::string>& args)
{
    TesseraProcess process(args);
    return process.wait();
}

ProcessResult runProgram(const std::string& executable, const std::vector<std::string>& args)
{
    TesseraProcess process(args, {}, executable);
    return process.wait();
}

std::string lastLine(const std::string& text)
{
    size_t end = text.find_last_not_of('\n');
    if (end == std::string::npos) return {};
    size_t begin = text.rfind('\n', end);
    begin = begin == std::string::npos ? 0 : begin + 1;
    return text.substr(begin, end - begin + 1);
}

std::vector<pid_t> childProcesses(pid_t pid)
{
    // Every thread's children: a program may fork from a thread other than its main one (mpirun does).
    std::vector<pid_t> children;
    std::error_code ec;
    for (const std::filesystem::directory_entry& task : std::filesystem::directory_iterator("/proc/" + std::to_string(pid) + "/task", ec)) {
        std::istringstream in(slurp(task.path() / "children"));
        for (pid_t child; in >> child;) children.push_back(child);
    }
    return children;
}

namespace {

// A process's arguments (Linux /proc; each ends with a NUL); empty for a zombie.
std::vector<std::string> argumentsOf(pid_t pid)
{
    std::string cmdline = slurp("/proc/" + std::to_string(pid) + "/cmdline");
    std::vector<std::string> args;
    for (size_t at = 0, end; (end = cmdline.find('\0', at)) != std::string::npos; at = end + 1)
        args.push_back(cmdline.substr(at, end - at));
    return args;
}

}  // namespace

long incarnationOf(pid_t worker)
{
    std::vector<std::string> args = argumentsOf(worker);
    for (size_t i = 0; i + 1 < args.size(); ++i)
        if (args[i] == "--incarnation") return std::atol(args[i + 1].c_str());
    return -1;
}

pid_t workerOfRank(pid_t pid, uint32_t rank)
{
    pid_t found = -1;
    long best = -1;
    for (pid_t child : childProcesses(pid)) {
        std::vector<std::string> args = argumentsOf(child);
        bool is_rank = false;
        long incarnation = 0;
        for (size_t i = 0; i + 1 < args.size(); ++i) {
            if (args[i] == "--rank" && args[i + 1] == std::to_string(rank)) is_rank = true;
            if (args[i] == "--incarnation") incarnation = std::atol(args[i + 1].c_str());
        }
        // A zombie (exited, not yet reaped) has no command line left: skipped above.
        if (is_rank && incarnation > best) {
            best = incarnation;
            found = child;
        }
    }
    return found;
}

bool processRunning(pid_t pid)
{
    // /proc/PID/stat: "PID (COMM) STATE ..."; COMM may hold spaces and parentheses.
    std::string stat = slurp("/proc/" + std::to_string(pid) + "/stat");
    size_t close = stat.rfind(')');
    if (close == std::string::npos || close + 2 >= stat.size()) return false;
    char state = stat[close + 2];
    return state != 'Z' && state != 'X';
}

std::vector<std::string> segmentsOf(pid_t pid)
{
    std::vector<std::string> names;
    std::string prefix = "tessera-" + std::to_string(pid) + "-";
    for (const auto& entry : std::filesystem::directory_iterator("/dev/shm"))
        if (entry.path().filename().string().starts_with(prefix)) names.push_back(entry.path().filename().string());
    return names;
}

void expectOneLineError(const ProcessResult& run, const std::string& must_contain)
{
    EXPECT_EQ(run.exit_code, 2) << run.err;
    EXPECT_EQ(std::count(run.err.begin(), run.err.end(), '\n'), 1) << run.err;
    EXPECT_NE(run.err.find(must_contain), std::string::npos) << run.err;
    EXPECT_NE(run.err.find("error"), std::string::npos) << run.err;
}

std::vector<pid_t> childrenWith(pid_t parent, const std::string& marker, size_t count, std::chrono::milliseconds timeout)
{
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    std::vector<pid_t> found;
    for (;;) {
        found.clear();
        for (pid_t child : childProcesses(parent))
            if (slurp("/proc/" + std::to_string(child) + "/cmdline").find(marker) != std::string::npos) found.push_back(child);
        if (found.size() == count || std::chrono::steady_clock::now() > deadline) return found;
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
}

std::set<std::string> shmEntries()
{
    std::set<std::string> names;
    for (const std::filesystem::directory_entry& e : std::filesystem::directory_iterator("/dev/shm")) names.insert(e.path().filename().string());
    return names;
}

std::vector<std::string> shmLeftBehind(const std::set<std::string>& before, const std::set<pid_t>& processes)
{
    std::vector<std::string> left;
    for (const std::string& name : shmEntries()) {
        if (before.count(name)) continue;
        pid_t owner = 0;
        if (std::sscanf(name.c_str(), "tessera-%d-", &owner) != 1 || processes.count(owner)) left.push_back(name);
    }
    return left;
}

}  // namespace tessera
