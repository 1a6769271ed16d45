# Finds Debian's double-precision Bullet through pkg-config and wraps it in one target, so that
# BT_USE_DOUBLE_PRECISION always travels with the libraries built with it (mixing them with a
# float build of the headers corrupts memory silently). The target is exported with the
# absolute paths found here, as Debian installs them.
include_guard(GLOBAL)

function(amppi_find_bullet)
  set(AMPPI_BULLET_FOUND FALSE PARENT_SCOPE)
  if(TARGET amppi_bullet_physics)
    set(AMPPI_BULLET_FOUND TRUE PARENT_SCOPE)
    return()
  endif()
  find_package(PkgConfig QUIET)
  if(NOT PKG_CONFIG_FOUND)
    return()
  endif()
  pkg_check_modules(AMPPI_BULLET_PC QUIET IMPORTED_TARGET GLOBAL bullet-float64>=3.24)
  if(NOT AMPPI_BULLET_PC_FOUND)
    return()
  endif()
  # The soft-body library that the .pc file lists is not used: link only what amppi needs.
  set(libs)
  foreach(name BulletDynamics-float64 BulletCollision-float64 LinearMath-float64)
    find_library(AMPPI_LIB_${name} NAMES ${name} HINTS ${AMPPI_BULLET_PC_LIBRARY_DIRS} REQUIRED)
    list(APPEND libs ${AMPPI_LIB_${name}})
  endforeach()
  add_library(amppi_bullet_physics INTERFACE)
  set_target_properties(amppi_bullet_physics PROPERTIES EXPORT_NAME bullet_physics)
  set(target amppi_bullet_physics)
  target_include_directories(${target} SYSTEM INTERFACE ${AMPPI_BULLET_PC_INCLUDE_DIRS})
  target_compile_definitions(${target} INTERFACE BT_USE_DOUBLE_PRECISION)
  target_link_libraries(${target} INTERFACE ${libs})
  set(AMPPI_BULLET_FOUND TRUE PARENT_SCOPE)
endfunction()
