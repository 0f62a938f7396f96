#pragma once
// The MPI calls' results, checked the one way the MPI transport's files check them: anything
// but MPI_SUCCESS (the communicators return errors, MPI_ERRORS_RETURN) becomes a TransportError
// naming the call and MPI's text for the error.

#include <mpi.h>

#include <string>

#include <fmt/format.h>

#include "transport/transport_error.h"

namespace tessera {

inline void checkMpi(int result, const char* call)
{
    if (result == MPI_SUCCESS) return;
    char text[MPI_MAX_ERROR_STRING];
    int length = 0;
    MPI_Error_string(result, text, &length);
    throw TransportError(fmt::format("{} failed: {}", call, std::string(text, size_t(length))));
}

}  // namespace tessera
