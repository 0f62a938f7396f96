#pragma once
// The frame exchange and the per-frame synchronisations (ALGORITHMS.md sections 2-3), behind
// one interface: shared memory now (shm_transport.h), MPI later. Nothing here may depend
// on how the bytes travel.
//
// Participants: workers 0..K-1, one per GPU, and the coordinator. A frame, as every
// worker runs it:
//   barrier(Camera)                      all start frame f with the same camera
//   render region_i; sendPiece(j, f, region_i ∩ tile_j, ...) for every j != i
//   barrier(Render)                      all pieces of f are written
//   receivePiece(j, f, tile image, tile_i) for every j != i
//   barrier(Display)                     all tiles of f are shown together
// Every sender sends exactly one message to every other worker per frame, an empty rect
// included, so that receivers never guess whether a piece is coming.

#include <cstdint>

#include "scene/screen_rect.h"
#include "transport/transport_error.h"
#include "util/image.h"

namespace tessera {

enum class SyncPoint {
    Camera,   // workers and the coordinator
    Render,   // workers only
    Display,  // workers and the coordinator
};

class Transport {
public:
    virtual ~Transport() = default;

    virtual uint32_t workerCount() const = 0;

    // Waits until every participant of `point` has arrived. Throws SyncError on timeout or
    // abort; whatever the participant's poll callback throws propagates.
    virtual void barrier(SyncPoint point) = 0;

    // Sends the `rect` part (full-screen pixel coordinates) of `source`, an image covering
    // `source_rect`, to worker `receiver` as frame `frame`'s piece. An empty rect sends a
    // header-only message. rect must lie inside source_rect and fit the transport's largest
    // piece. Blocks while the receiver has not read earlier pieces; throws SyncError then.
    virtual void sendPiece(uint32_t receiver, uint64_t frame, const PixelRect& rect, const ImageRgba8& source,
                           const PixelRect& source_rect) = 0;

    // Receives worker `sender`'s piece of frame `frame` and pastes it into `target`, an image
    // covering `target_rect`; returns the piece's rect (empty for an empty piece). A piece
    // of another frame, or one not inside target_rect, is a TransportError. Blocks until
    // the piece arrives; throws SyncError on timeout or abort.
    virtual PixelRect receivePiece(uint32_t sender, uint64_t frame, ImageRgba8& target,
                                   const PixelRect& target_rect) = 0;

    // Ends the run for everybody: every participant's blocked or later call fails with
    // SyncError("... aborted"). Callers that catch a SyncError usually call it too, so that
    // the others stop waiting at once rather than at their own timeout.
    virtual void abort() = 0;
};

}  // namespace tessera
