// OpenVDB's one-time registration of grid types, shared by the .cpp files that use OpenVDB
// (this header itself stays free of OpenVDB).
#pragma once

namespace nlgeo {

/// Calls openvdb::initialize() once per process; thread-safe, cheap after the first call.
void ensure_openvdb_initialized();

}  // namespace nlgeo
