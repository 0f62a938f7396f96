#pragma once
// Who takes part in a wall run right now: the coordinator's decision, which every transport
// end follows.
//
// A run has K ranks (worker slots), one per tile. A rank is served by a sequence of worker
// processes, its incarnations 0, 1, 2, ...: a process that dies (or hangs and is declared
// dead) is replaced by the next incarnation. Each change of who is live starts a new epoch.
// Everything a process writes that another reads lives in memory that belongs to its own
// incarnation (slot incarnation % 2 of its rank), and readers only read the slots the current
// membership names: a process declared dead is fenced off even if it keeps running, and the
// coordinator reuses its slot only once it has been reaped.

#include <bit>
#include <cstdint>

namespace tessera {

inline constexpr uint32_t kMaxRanks = 64;

// Every barrier arrival and pixel message is stamped with (epoch, frame), packed so that
// later frames and later epochs compare greater, and plus one, so that no ticket is 0: the
// value of an arrival word nobody has written yet.
inline constexpr uint32_t kTicketFrameBits = 40;
inline constexpr uint64_t kMaxTicketFrame = (uint64_t(1) << kTicketFrameBits) - 2;
inline constexpr uint64_t kMaxTicketEpoch = (uint64_t(1) << (64 - kTicketFrameBits)) - 1;
inline constexpr uint64_t ticketOf(uint64_t epoch, uint64_t frame) { return ((epoch << kTicketFrameBits) | frame) + 1; }
inline constexpr uint64_t frameOfTicket(uint64_t ticket) { return (ticket - 1) & ((uint64_t(1) << kTicketFrameBits) - 1); }
inline constexpr uint64_t epochOfTicket(uint64_t ticket) { return (ticket - 1) >> kTicketFrameBits; }

struct Membership {
    uint64_t epoch = 0;
    uint32_t ranks = 0;  // K
    uint64_t live = 0;   // bit r: rank r takes part in this epoch
    uint32_t incarnation[kMaxRanks] = {};

    bool isLive(uint32_t rank) const { return rank < ranks && ((live >> rank) & 1u) != 0; }
    uint32_t liveCount() const { return uint32_t(std::popcount(live)); }
    uint32_t slotOf(uint32_t rank) const { return incarnation[rank] % 2; }
    // The index of a live rank among the live ones (its leaf in the epoch's GPU tree).
    uint32_t liveIndex(uint32_t rank) const { return uint32_t(std::popcount(live & ((uint64_t(1) << rank) - 1))); }
    // The rank of the i-th live rank.
    uint32_t liveRank(uint32_t index) const
    {
        uint64_t bits = live;
        for (uint32_t i = 0; i < index; ++i) bits &= bits - 1;
        return uint32_t(std::countr_zero(bits));
    }
    bool operator==(const Membership&) const = default;
};

// Epoch 0 of `ranks` ranks, every one live in its first incarnation: how a run starts.
inline Membership everyoneLive(uint32_t ranks)
{
    Membership m;
    m.ranks = ranks;
    m.live = ranks >= 64 ? ~uint64_t(0) : (uint64_t(1) << ranks) - 1;
    return m;
}

}  // namespace tessera
