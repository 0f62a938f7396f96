#pragma once
// The errors that end a command with their own exit code, each carrying one line meant for
// the user ("FILE: problem"), which the command line prints:
//   InputError   something from outside the program is wrong: a file, a scene spec, a
//                command-line value (kExitBadInput)
//   DeviceError  the input is fine but the machine cannot do it: no Vulkan device, a missing
//                feature or extension, too little device memory (kExitDevice)
// A caller's misuse of an interface is a std::logic_error (invalid_argument, ...): a bug, not
// the user's input. Anything else is a fault of the program or the system, reported with exit
// code 1 (kExitFault).

#include <stdexcept>
#include <string>

#include <fmt/format.h>

namespace tessera {

inline constexpr int kExitFault = 1;
inline constexpr int kExitBadInput = 2;
inline constexpr int kExitDevice = 3;

class InputError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

class DeviceError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

// Throws InputError with a formatted one-line message.
template <typename... Args>
[[noreturn]] void failInput(fmt::format_string<Args...> format, Args&&... args)
{
    throw InputError(fmt::format(format, std::forward<Args>(args)...));
}

// Throws DeviceError with a formatted one-line message.
template <typename... Args>
[[noreturn]] void failDevice(fmt::format_string<Args...> format, Args&&... args)
{
    throw DeviceError(fmt::format(format, std::forward<Args>(args)...));
}

}  // namespace tessera
