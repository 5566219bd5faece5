// Internal to mira::nn: the names of the core blob format (core/blob.h) that network and
// optimiser blobs use.
#pragma once

#include "mira/core/blob.h"

namespace mira::nn {

// The blob format lives in core (every checkpoint uses it).
using core::BlobReader;
using core::BlobWriter;
using core::ReadScalars;

}  // namespace mira::nn
