// amppi's version as macros, for code that must know which amppi it was built against.
// Kept equal to project(amppi VERSION ...) in CMakeLists.txt: the package tests build a consumer
// that static_asserts these against the version CMake reports (tests/package/consumer).
#pragma once

/// Major version: changes break the API.
#define AMPPI_VERSION_MAJOR 0
/// Minor version: find_package(amppi X.Y) accepts X.Y.* only (SameMinorVersion).
#define AMPPI_VERSION_MINOR 1
/// Patch version.
#define AMPPI_VERSION_PATCH 0
/// "MAJOR.MINOR.PATCH".
#define AMPPI_VERSION "0.1.0"
