#include "wall/run_control.h"

#include <cstring>

#include "util/text.h"

namespace tessera {

void describeWall(RunDescription& run, const WallLayout& wall)
{
    run.rows = wall.rows;
    run.columns = wall.columns;
    run.tile_width = wall.tile_width;
    run.tile_height = wall.tile_height;
    run.bezel_x = wall.bezel_x;
    run.bezel_y = wall.bezel_y;
    for (uint32_t t = 0; t < wall.tiles(); ++t) {
        TileWindow window = wall.windowOf(t);
        copyName(run.windows[t].display, window.display, "display");
        run.windows[t].x = window.x;
        run.windows[t].y = window.y;
    }
}

WallLayout wallOf(const RunDescription& run)
{
    WallLayout wall;
    wall.rows = run.rows;
    wall.columns = run.columns;
    wall.tile_width = run.tile_width;
    wall.tile_height = run.tile_height;
    wall.bezel_x = run.bezel_x;
    wall.bezel_y = run.bezel_y;
    for (uint32_t t = 0; t < run.workers; ++t)
        wall.windows.push_back({std::string(run.windows[t].display, strnlen(run.windows[t].display, sizeof run.windows[t].display)),
                                run.windows[t].x, run.windows[t].y});
    return wall;
}

void publishState(PublishedBlock& block, const PublishedState& state)
{
    uint64_t words[sizeof(PublishedState) / 8];
    std::memcpy(words, &state, sizeof words);
    uint64_t sequence = block.sequence.load(std::memory_order_relaxed);
    block.sequence.store(sequence + 1, std::memory_order_relaxed);
    // release on every word: a reader that sees a new word (acquire) sees the odd sequence too.
    for (size_t i = 0; i < std::size(words); ++i) std::atomic_ref<uint64_t>(block.words[i]).store(words[i], std::memory_order_release);
    // SYNC POINT release: pairs with the acquire load of the sequence in readState().
    block.sequence.store(sequence + 2, std::memory_order_release);
    // SYNC POINT release: pairs with the transport's acquire of the epoch in every wait.
    block.epoch.store(state.membership.epoch, std::memory_order_release);
}

PublishedState readState(const PublishedBlock& block, uint64_t& sequence)
{
    uint64_t words[sizeof(PublishedState) / 8];
    for (;;) {
        uint64_t before = block.sequence.load(std::memory_order_acquire);
        if (before % 2 == 0) {
            // acquire on every word: the sequence below is read after them, and sees the writer's
            // odd value if any word came from a write in progress.
            for (size_t i = 0; i < std::size(words); ++i)
                words[i] = std::atomic_ref<uint64_t>(const_cast<uint64_t&>(block.words[i])).load(std::memory_order_acquire);
            if (block.sequence.load(std::memory_order_relaxed) == before) {
                sequence = before;
                PublishedState state;
                std::memcpy(&state, words, sizeof state);
                return state;
            }
        }
    }
}

}  // namespace tessera
