#pragma once
// nlohmann::json's error messages, as one line a user can read.

#include <exception>
#include <string>

namespace tessera {

// "[json.exception.parse_error.101] parse error at line 1..." -> "parse error at line 1...".
inline std::string jsonErrorText(const std::exception& e)
{
    std::string what = e.what();
    size_t bracket = what.find("] ");
    return what.starts_with("[json.exception.") && bracket != std::string::npos ? what.substr(bracket + 2) : what;
}

}  // namespace tessera
