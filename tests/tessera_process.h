#pragma once
// Running the tessera executable from a test as a user would: a real process, its exit
// code and what it printed.

#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

namespace tessera {

struct ProcessResult {
    int exit_code = -1;  // 128 + signal when killed
    std::string out;
    std::string err;
};

// A tessera process started in the background; its output goes to files.
class TesseraProcess {
public:
    // `environment`: NAME=VALUE settings added to the child's environment; `executable`: another
    // program than tessera.
    explicit TesseraProcess(const std::vector<std::string>& args, const std::vector<std::string>& environment = {},
                            const std::string& executable = {});
    ~TesseraProcess();  // kills it if still running
    TesseraProcess(const TesseraProcess&) = delete;
    TesseraProcess& operator=(const TesseraProcess&) = delete;

    pid_t pid() const { return pid_; }
    std::string err() const;  // what it wrote to stderr so far
    // Waits up to `timeout`; kills it and fails the result (exit_code -1) if it is still running.
    ProcessResult wait(std::chrono::milliseconds timeout = std::chrono::minutes(10));

private:
    pid_t pid_ = -1;
    std::filesystem::path out_path_, err_path_;
};

// Runs tessera with `args` to the end.
ProcessResult runTessera(const std::vector<std::string>& args);
// Runs another program (a script of launch/, say) with `args` to the end.
ProcessResult runProgram(const std::string& executable, const std::vector<std::string>& args);

std::string slurp(const std::filesystem::path& path);

// The last line of what a process printed, without its newline.
std::string lastLine(const std::string& text);

// A fresh directory under the temporary directory, unique to this test process.
std::filesystem::path freshTempDir(const std::string& name);

// A fresh directory that is removed at the end of the test, unless the test failed (then it
// is kept, and named in the log, for a look at what the run wrote).
class ScopedTempDir {
public:
    explicit ScopedTempDir(const std::string& name) : path_(freshTempDir(name)) {}
    ~ScopedTempDir();
    ScopedTempDir(const ScopedTempDir&) = delete;
    ScopedTempDir& operator=(const ScopedTempDir&) = delete;
    const std::filesystem::path& path() const { return path_; }
    std::filesystem::path operator/(const std::string& name) const { return path_ / name; }
    std::string string() const { return path_.string(); }

private:
    std::filesystem::path path_;
};

// The process ids of `pid`'s children (Linux /proc).
std::vector<pid_t> childProcesses(pid_t pid);
// The child of `pid` that runs as tessera-worker --rank `rank` (from its command line) with
// the highest --incarnation, or -1.
pid_t workerOfRank(pid_t pid, uint32_t rank);
// The --incarnation of a tessera-worker process (from its command line), or -1.
long incarnationOf(pid_t worker);

// Whether `pid` runs (or is stopped): false once it exited, also while it is a zombie nobody reaped.
bool processRunning(pid_t pid);

// The children of `parent` whose command line contains `marker`, waited for up to `timeout`
// until there are `count` of them (fewer when the time ran out).
std::vector<pid_t> childrenWith(pid_t parent, const std::string& marker, size_t count, std::chrono::milliseconds timeout);

// Every name in /dev/shm.
std::set<std::string> shmEntries();
// The names in /dev/shm not in `before` but Tessera segments of processes other than
// `processes` (tests that ctest runs beside this one make their own, named after their pids).
std::vector<std::string> shmLeftBehind(const std::set<std::string>& before, const std::set<pid_t>& processes);

// Shared-memory segments in /dev/shm named after process `pid`.
std::vector<std::string> segmentsOf(pid_t pid);

// The error line is the only line on stderr (logging is switched off), exit code 2.
void expectOneLineError(const ProcessResult& run, const std::string& must_contain);

}  // namespace tessera
