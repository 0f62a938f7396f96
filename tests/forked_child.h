#pragma once
// Test helpers for code that runs in several processes: anonymous shared memory that forked
// children inherit at the same address, and a forked child that reports through its exit code.
// Children never use gtest: they report through their exit code (and stderr) and _exit().
#include <signal.h>
#include <sys/mman.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>

namespace tessera {

using TestClock = std::chrono::steady_clock;

inline constexpr int kChildThrew = 100;


// Anonymous shared memory, inherited by forked children at the same address.
class SharedMapping {
public:
    explicit SharedMapping(size_t bytes) : bytes_(bytes)
    {
        data_ = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_SHARED | MAP_ANONYMOUS, -1, 0);
        if (data_ == MAP_FAILED) throw std::runtime_error("mmap failed");
    }
    ~SharedMapping() { munmap(data_, bytes_); }
    SharedMapping(const SharedMapping&) = delete;
    SharedMapping& operator=(const SharedMapping&) = delete;
    void* data() const { return data_; }
    size_t size() const { return bytes_; }

private:
    void* data_;
    size_t bytes_;
};

// A forked process running `body`; its return value is the exit code. A child still
// running when the object goes (a failed test) is killed, so nothing is left behind.
class Child {
public:
    explicit Child(const std::function<int()>& body)
    {
        std::fflush(nullptr);  // nothing buffered twice
        pid_ = fork();
        if (pid_ < 0) throw std::runtime_error("fork failed");
        if (pid_ == 0) {
            int code = kChildThrew;
            try {
                code = body();
            } catch (const std::exception& e) {
                std::fprintf(stderr, "child %d threw: %s\n", getpid(), e.what());
            }
            _exit(code);
        }
    }
    ~Child()
    {
        if (!status_) {
            ::kill(pid_, SIGKILL);
            wait();
        }
    }
    Child(const Child&) = delete;
    Child& operator=(const Child&) = delete;

    pid_t pid() const { return pid_; }
    void kill() const { ::kill(pid_, SIGKILL); }
    // Exit code, or 128 + signal number.
    int wait()
    {
        while (!status_) {
            int status = 0;
            if (waitpid(pid_, &status, 0) == pid_) status_ = decode(status);
        }
        return *status_;
    }
    // Like wait() but without blocking: nothing while the child runs.
    std::optional<int> poll()
    {
        int status = 0;
        if (!status_ && waitpid(pid_, &status, WNOHANG) == pid_) status_ = decode(status);
        return status_;
    }

private:
    static int decode(int status) { return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status); }

    pid_t pid_;
    std::optional<int> status_;
};

// In a child: prints what failed and gives the exit code.
inline int childFailure(int code, const std::string& what)
{
    std::fprintf(stderr, "child %d: %s\n", getpid(), what.c_str());
    return code;
}

template <typename F>
std::string errorOf(F&& f)
{
    try {
        f();
    } catch (const std::exception& e) {
        return e.what();
    }
    return "(no exception)";
}

inline long millisSince(TestClock::time_point start)
{
    return long(std::chrono::duration_cast<std::chrono::milliseconds>(TestClock::now() - start).count());
}

inline bool segmentExists(const std::string& name) { return access(("/dev/shm/" + name).c_str(), F_OK) == 0; }

}  // namespace tessera
