#pragma once
// The frame exchange and the per-frame synchronisations (docs/algorithms.md sections 2-3), behind
// one interface: shared memory on one machine (shm_transport.h), MPI between machines
// (mpi_transport.h). Nothing
// here depends on how the bytes travel, nor on the scene: the transport moves pixels.
//
// Participants: the live workers of the current membership (membership.h), one per GPU, and
// the coordinator. A frame, as every worker runs it:
//   barrier(Camera, f)      all start frame f with the same camera
//   render region_i
//   barrier(Render, f)      every region of f is rendered
//   exchange(f, ...)        one message to every other live worker: region_i ∩ each tile it
//                           displays (no rectangle at all when they miss); one message from each
//   barrier(Display, f)     all tiles of f are shown together
// Every sender sends exactly one message to every other live worker per frame, so that
// receivers never guess whether a piece is coming, and the scheme maps onto point-to-point
// messages. When the membership changes (a worker died, or one rejoined), every wait ends
// with MembershipChanged: the frame is abandoned and run again under the new membership.

#include <cstdint>
#include <span>

#include "transport/membership.h"
#include "transport/piece_stream.h"
#include "transport/transport_error.h"
#include "util/image.h"
#include "util/pixel_rect.h"

namespace tessera {

enum class SyncPoint : uint32_t {
    Camera = 0,   // workers and the coordinator
    Render = 1,   // workers only
    Display = 2,  // workers and the coordinator
};

const char* syncPointName(SyncPoint point);

// What a worker sends one other worker in a frame: these rectangles of its region's image.
struct PiecesTo {
    uint32_t receiver = 0;
    std::span<const PixelRect> rects;  // inside the region; one per tile of the receiver's it meets
};

struct ExchangeStats {
    uint64_t bytes_sent = 0;      // pixel bytes
    uint64_t bytes_received = 0;
    uint64_t bytes_sent_between_nodes = 0;  // of bytes_sent, to workers on other machines (0 within one)
};

class Transport {
public:
    virtual ~Transport() = default;

    // Takes part in `membership`'s epoch from now on. Called before this process's first
    // barrier of the epoch; resets its own ends of every ring (nobody else touches them then:
    // the barriers of the previous epoch are over for everyone, those of this one not begun).
    virtual void join(const Membership& membership) = 0;

    // Arrives at `point` of `frame` and waits until every participant has. Throws
    // MembershipChanged when the epoch changes meanwhile, SyncError on timeout or abort;
    // whatever the poll callback throws propagates.
    virtual void barrier(SyncPoint point, uint64_t frame) = 0;

    // The frame exchange: sends `outgoing` (exactly one entry per other live worker) from
    // `source`, an image covering `source_rect`, and receives one message from every other live
    // worker into `targets`, all at once, so that rings smaller than a message cannot deadlock.
    // Throws as barrier() does, and TransportError for a malformed message.
    virtual ExchangeStats exchange(uint64_t frame, std::span<const PiecesTo> outgoing, const ImageRgba8& source,
                                   const PixelRect& source_rect, TileTargets targets) = 0;

    // Ends the run for everybody: every participant's blocked or later call fails with
    // SyncError("... aborted").
    virtual void abort() = 0;
};

}  // namespace tessera
