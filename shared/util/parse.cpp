#include "util/parse.h"

#include <charconv>
#include <cmath>
#include <string>

#include "util/error.h"

namespace tessera {

uint64_t parseCount(std::string_view text, std::string_view what)
{
    if (text.empty()) failInput("{}: expected a count such as 500K, 2M or 1500000, got nothing", what);
    double scale = 1.0;
    switch (text.back()) {
    case 'k': case 'K': scale = 1e3; break;
    case 'm': case 'M': scale = 1e6; break;
    case 'g': case 'G': scale = 1e9; break;
    default: break;
    }
    std::string_view digits = scale == 1.0 ? text : text.substr(0, text.size() - 1);
    double value = 0.0;
    auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), value);
    if (ec != std::errc() || end != digits.data() + digits.size() || digits.empty() || !std::isfinite(value) ||
        value < 0.0 || value * scale > 1e15)
        failInput("{}: expected a count such as 500K, 2M or 1500000, got '{}'", what, text);
    return static_cast<uint64_t>(std::llround(value * scale));
}

uint64_t parseTriangleBudget(std::string_view text, std::string_view what)
{
    if (text == "full") return UINT64_MAX;
    uint64_t n = parseCount(text, what);
    if (n == 0) failInput("{}: expected a positive triangle count or 'full', got '{}'", what, text);
    return n;
}

uint64_t parseBytes(std::string_view text, std::string_view what)
{
    std::string_view digits = text;
    if (digits.ends_with("iB")) digits.remove_suffix(2);
    else if (digits.ends_with("B")) digits.remove_suffix(1);
    double scale = 1.0;
    if (!digits.empty()) {
        switch (digits.back()) {
        case 'k': case 'K': scale = 1024.0; break;
        case 'm': case 'M': scale = 1024.0 * 1024.0; break;
        case 'g': case 'G': scale = 1024.0 * 1024.0 * 1024.0; break;
        case 't': case 'T': scale = 1024.0 * 1024.0 * 1024.0 * 1024.0; break;
        default: break;
        }
        if (scale != 1.0) digits.remove_suffix(1);
    }
    double value = 0.0;
    auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), value);
    if (ec != std::errc() || end != digits.data() + digits.size() || digits.empty() || !std::isfinite(value) ||
        !(value > 0.0) || value * scale > 1e18)
        failInput("{}: expected a size such as 512M, 2G or 300000000 (bytes), got '{}'", what, text);
    return static_cast<uint64_t>(std::llround(value * scale));
}

static uint32_t parsePositive(std::string_view text, std::string_view what, std::string_view whole)
{
    uint32_t value = 0;
    auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
    if (ec != std::errc() || end != text.data() + text.size() || text.empty() || value == 0)
        failInput("{}: expected AxB with positive whole numbers, got '{}'", what, whole);
    return value;
}

std::pair<uint32_t, uint32_t> parseExtent(std::string_view text, std::string_view what)
{
    size_t x = text.find_first_of("xX");
    if (x == std::string_view::npos) failInput("{}: expected AxB such as 1920x1080, got '{}'", what, text);
    return {parsePositive(text.substr(0, x), what, text), parsePositive(text.substr(x + 1), what, text)};
}

}  // namespace tessera
