#pragma once
// Text into the fixed-size character fields of shared-memory structs, and messages made one line.

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <stdexcept>
#include <string>
#include <string_view>

#include "util/error.h"

namespace tessera {

// Copies at most N-1 characters of `from` into `to`, always terminated (a message may be cut).
template <size_t N>
void copyText(char (&to)[N], std::string_view from)
{
    size_t n = std::min(from.size(), N - 1);
    std::memcpy(to, from.data(), n);
    to[n] = '\0';
}

// Copies all of `from` into `to`; a name that does not fit is an InputError naming `what`.
template <size_t N>
void copyName(char (&to)[N], std::string_view from, std::string_view what)
{
    if (from.size() >= N) failInput("{} '{}' is longer than {} characters", what, from, N - 1);
    std::memcpy(to, from.data(), from.size());
    to[from.size()] = '\0';
}

// The text of a terminated fixed-size field another process wrote; a field without its
// terminator is a std::runtime_error naming `what`.
template <size_t N>
std::string terminatedText(const char (&field)[N], std::string_view what)
{
    size_t n = strnlen(field, N);
    if (n == N) throw std::runtime_error(fmt::format("the {} name is not terminated", what));
    return std::string(field, n);
}

// A message of several lines (tinygltf's) as one: its lines joined with "; ", other control
// characters blanked, trailing spaces, dots and semicolons dropped.
inline std::string oneLine(std::string_view text)
{
    std::string out;
    bool line_break = false;
    for (char c : text) {
        if (c == '\n' || c == '\r') {
            line_break = true;
            continue;
        }
        if (line_break && !out.empty()) out += "; ";
        line_break = false;
        out += static_cast<unsigned char>(c) < 0x20 ? ' ' : c;
    }
    while (!out.empty() && (out.back() == ' ' || out.back() == '.' || out.back() == ';')) out.pop_back();
    return out;
}

// 100001700 -> "100,001,700".
inline std::string groupedNumber(uint64_t value)
{
    std::string digits = std::to_string(value), out;
    for (size_t i = 0; i < digits.size(); ++i) {
        if (i > 0 && (digits.size() - i) % 3 == 0) out += ',';
        out += digits[i];
    }
    return out;
}

}  // namespace tessera
