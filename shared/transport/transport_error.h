#pragma once
// The errors of the transport layer: one line each, naming what failed (a segment, a ring,
// a barrier) and why. Workers log them and exit; the coordinator ends the run.

#include <stdexcept>

namespace tessera {

// Shared memory could not be created, opened or mapped, or what another process put there
// is malformed (wrong magic, version, size, frame number).
class TransportError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

// A wait ended without its partner: "timed out after N ms waiting for ..." or "... aborted".
class SyncError : public TransportError {
public:
    using TransportError::TransportError;
};

// The membership changed (a worker died or rejoined) while this process worked on a frame, or
// what it read belongs to an incarnation that is no longer current: not a failure. The frame
// in flight is abandoned and started again under the new membership.
class MembershipChanged : public TransportError {
public:
    using TransportError::TransportError;
};
using StaleView = MembershipChanged;

}  // namespace tessera
