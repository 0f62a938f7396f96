#pragma once
// Errors that come from outside the program: a file, a scene spec, a command-line value.
// They carry one line meant for the user ("FILE: problem"); the command line prints it and
// exits with kExitBadInput. Programming errors stay asserts.

#include <stdexcept>
#include <string>

#include <fmt/format.h>

namespace tessera {

inline constexpr int kExitBadInput = 2;

class InputError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

// Throws InputError with a formatted one-line message.
template <typename... Args>
[[noreturn]] void failInput(fmt::format_string<Args...> format, Args&&... args)
{
    throw InputError(fmt::format(format, std::forward<Args>(args)...));
}

}  // namespace tessera
