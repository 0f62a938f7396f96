#pragma once
// --save-frames LIST, --trace-frames LIST: which frames of a run to write out or to trace.
//
//   "last" (the default), "all", "none", or a comma list of frame numbers and ranges, a range
//   with an optional step: "0,10,100-120,0-100000/50". Frames are counted from 0 over the whole
//   run (a looping path keeps counting).

#include <cstdint>
#include <string_view>
#include <utility>
#include <vector>

namespace tessera {

class FrameList {
public:
    // Throws InputError naming `option`.
    static FrameList parse(std::string_view text, std::string_view option = "--save-frames");

    bool contains(uint64_t frame, uint64_t frame_count) const;
    // The largest frame named explicitly (0 if none), to check it against the run's length.
    uint64_t largestNamed() const;
    bool includesLast() const { return last_; }
    bool empty() const { return !all_ && !last_ && ranges_.empty(); }

private:
    bool all_ = false;
    bool last_ = false;
    struct Range {
        uint64_t first, last, step;  // inclusive, step >= 1
    };
    std::vector<Range> ranges_;
};

}  // namespace tessera
