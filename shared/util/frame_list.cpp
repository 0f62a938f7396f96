#include "util/frame_list.h"

#include <algorithm>
#include <charconv>

#include "util/error.h"

namespace tessera {

namespace {

uint64_t parseFrame(std::string_view item, std::string_view whole, std::string_view option)
{
    uint64_t value = 0;
    auto [end, ec] = std::from_chars(item.data(), item.data() + item.size(), value);
    if (item.empty() || ec != std::errc() || end != item.data() + item.size())
        failInput("{}: expected last, all, none or frame numbers and ranges like 0,10,20-30,0-1000/50, got '{}'", option, whole);
    return value;
}

}  // namespace

FrameList FrameList::parse(std::string_view text, std::string_view option)
{
    FrameList list;
    if (text == "none") return list;
    if (text == "all") {
        list.all_ = true;
        return list;
    }
    size_t start = 0;
    while (start <= text.size()) {
        size_t comma = std::min(text.find(',', start), text.size());
        std::string_view item = text.substr(start, comma - start);
        if (item == "last") {
            list.last_ = true;
        } else if (size_t dash = item.find('-'); dash != std::string_view::npos) {
            size_t slash = item.find('/');
            std::string_view end = item.substr(dash + 1, slash == std::string_view::npos ? std::string_view::npos : slash - dash - 1);
            uint64_t first = parseFrame(item.substr(0, dash), text, option), last = parseFrame(end, text, option);
            uint64_t step = slash == std::string_view::npos ? 1 : parseFrame(item.substr(slash + 1), text, option);
            if (last < first) failInput("{}: range '{}' ends before it starts", option, item);
            if (step == 0) failInput("{}: range '{}' has a step of 0", option, item);
            list.ranges_.push_back({first, last, step});
        } else {
            uint64_t frame = parseFrame(item, text, option);
            list.ranges_.push_back({frame, frame, 1});
        }
        start = comma + 1;
    }
    return list;
}

bool FrameList::contains(uint64_t frame, uint64_t frame_count) const
{
    if (all_ || (last_ && frame + 1 == frame_count)) return true;
    return std::any_of(ranges_.begin(), ranges_.end(),
                       [&](const Range& r) { return frame >= r.first && frame <= r.last && (frame - r.first) % r.step == 0; });
}

uint64_t FrameList::largestNamed() const
{
    uint64_t largest = 0;
    for (const auto& r : ranges_) largest = std::max(largest, r.first);
    return largest;
}

}  // namespace tessera
