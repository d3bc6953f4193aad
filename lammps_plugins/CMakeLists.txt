# Builds tribodemplugin.so against the PyPI `lammps` wheel (docs/architecture.md, "Building"):
# the wheel's CMake package is broken, so find its headers through Python, take MPICH's
# headers from the `mpich` distribution, and link nothing: LAMMPS and MPI symbols resolve
# when the module is loaded into `lmp` or into Python's liblammps.
# Against another LAMMPS (a cluster's module, a source tree: docs/cluster.md) this folder is also a
# CMake project of its own:
#   cmake -S lammps_plugins -B build -DLAMMPS_HEADERS=<prefix>/include/lammps|<lammps>/src \
#         -DCMAKE_CXX_COMPILER=mpicxx     (the compiler and MPI that built that LAMMPS)
# LAMMPS_HEADERS: the folder of pointers.h (an installation's include/lammps, or a source tree's
# src/, or the source tree itself); MPI's headers then come from find_package(MPI). The version
# string the plugin is built for: version.h beside the headers (source trees), else
# -DLAMMPS_VERSION="22 Jul 2025", else the pip `lammps` distribution's; the plugin refuses to load
# into any other version (tribodem_plugin.cpp).
cmake_minimum_required(VERSION 3.20)
if(CMAKE_SOURCE_DIR STREQUAL CMAKE_CURRENT_SOURCE_DIR)
  project(tribodem_plugins LANGUAGES CXX)
endif()
set(LAMMPS_HEADERS "" CACHE PATH "LAMMPS headers (folder of pointers.h); empty: the pip lammps wheel's")
set(LAMMPS_VERSION "" CACHE STRING "LAMMPS version string, e.g. '22 Jul 2025' (when no version.h is found)")
find_package(Python3 COMPONENTS Interpreter)

if(LAMMPS_HEADERS)
  get_filename_component(LAMMPS_HEADERS "${LAMMPS_HEADERS}" ABSOLUTE)
  if(EXISTS "${LAMMPS_HEADERS}/src/pointers.h")  # the root of a source tree
    set(LAMMPS_INCLUDE_DIR "${LAMMPS_HEADERS}/src")
  else()
    set(LAMMPS_INCLUDE_DIR "${LAMMPS_HEADERS}")
  endif()
  if(NOT EXISTS "${LAMMPS_INCLUDE_DIR}/pointers.h")
    message(FATAL_ERROR "LAMMPS_HEADERS=${LAMMPS_HEADERS}: no pointers.h there (give an installation's "
                        "include/lammps or a source tree's src/)")
  endif()
  find_package(MPI REQUIRED COMPONENTS CXX)
  set(MPICH_INCLUDE_DIR "${MPI_CXX_INCLUDE_DIRS}")
  set(TRIBODEM_LINK_MPI ON)
else()
  if(NOT Python3_FOUND)
    message(FATAL_ERROR "Python 3 not found: needed to find the pip lammps wheel (or give -DLAMMPS_HEADERS=...)")
  endif()
  execute_process(
    COMMAND ${Python3_EXECUTABLE} -c
    "import importlib.util, os; s = importlib.util.find_spec('lammps'); print(os.path.join(os.path.dirname(s.origin), 'include', 'lammps'))"
    OUTPUT_VARIABLE LAMMPS_INCLUDE_DIR OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE _rc)
  if(NOT _rc EQUAL 0 OR NOT EXISTS "${LAMMPS_INCLUDE_DIR}/pointers.h")
    message(FATAL_ERROR "LAMMPS headers not found (pip package `lammps` missing?): '${LAMMPS_INCLUDE_DIR}'")
  endif()
  execute_process(
    COMMAND ${Python3_EXECUTABLE} -c
    "import importlib.metadata as m; print([str(f.locate().parent) for f in m.files('mpich') if str(f).endswith('include/mpi.h')][0])"
    OUTPUT_VARIABLE MPICH_INCLUDE_DIR OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE _rc)
  if(NOT _rc EQUAL 0 OR NOT EXISTS "${MPICH_INCLUDE_DIR}/mpi.h")
    message(FATAL_ERROR "MPICH headers not found (pip package `mpich` missing?)")
  endif()
  set(TRIBODEM_LINK_MPI OFF)
endif()

# The version string the plugin is built for (LAMMPS compares it at load; the plugin refuses another).
if(EXISTS "${LAMMPS_INCLUDE_DIR}/version.h")
  file(STRINGS "${LAMMPS_INCLUDE_DIR}/version.h" _version REGEX "#define LAMMPS_VERSION ")
  string(REGEX REPLACE ".*LAMMPS_VERSION \"([^\"]+)\".*" "\\1" LAMMPS_VERSION_STRING "${_version}")
elseif(LAMMPS_VERSION)
  set(LAMMPS_VERSION_STRING "${LAMMPS_VERSION}")
elseif(Python3_FOUND)
  execute_process(
    COMMAND ${Python3_EXECUTABLE} -c
    "import importlib.metadata as m, datetime as d; y, mo, da = m.version('lammps').split('.')[:3]; print(d.date(int(y), int(mo), int(da)).strftime('%-d %b %Y'))"
    OUTPUT_VARIABLE LAMMPS_VERSION_STRING OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE _rc)
endif()
if(NOT LAMMPS_VERSION_STRING)
  message(FATAL_ERROR "the LAMMPS version is unknown (no version.h beside the headers): give "
                      "-DLAMMPS_VERSION=\"<the date lmp -h prints, e.g. 22 Jul 2025>\"")
endif()
message(STATUS "LAMMPS ${LAMMPS_VERSION_STRING}: headers ${LAMMPS_INCLUDE_DIR}; MPI headers ${MPICH_INCLUDE_DIR}")

file(GLOB TRIBODEM_PLUGIN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(tribodemplugin MODULE ${TRIBODEM_PLUGIN_SOURCES})
target_include_directories(tribodemplugin PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${LAMMPS_INCLUDE_DIR} ${MPICH_INCLUDE_DIR})
target_compile_definitions(tribodemplugin PRIVATE LAMMPS_SMALLBIG)
# only the registration file needs the version: a generated header that only it includes, rewritten
# only when the version changes, so that another version recompiles that file alone (a per-source
# definition would change the target's flags.make, and the Makefile generator would rebuild every file)
file(CONFIGURE OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/tribodem_lammps_version.h
     CONTENT "#define LAMMPS_VERSION_STRING \"@LAMMPS_VERSION_STRING@\"\n" @ONLY)
target_include_directories(tribodemplugin PRIVATE ${CMAKE_CURRENT_BINARY_DIR})
target_compile_features(tribodemplugin PRIVATE cxx_std_17)
# -O3 except in a Debug build (CMAKE_BUILD_TYPE=Debug: the compiler's -O0, for debuggers; the tests'
# quick build of this project, tests/test_cluster_build.py)
target_compile_options(tribodemplugin PRIVATE $<$<NOT:$<CONFIG:Debug>>:-O3> -Wall -Wextra -Wno-unused-parameter)
if(TRIBODEM_LINK_MPI)  # a site build: the MPI of the site's LAMMPS (the wheel's build links nothing)
  target_link_libraries(tribodemplugin PRIVATE MPI::MPI_CXX)
endif()
# pair coul/patch: its Coulomb kernel loops vectorise only without errno from sqrt
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/pair_coul_patch.cpp PROPERTIES COMPILE_OPTIONS -fno-math-errno)
# LAMMPS auto-loads files named *plugin.so from LAMMPS_PLUGIN_PATH.
set_target_properties(tribodemplugin PROPERTIES PREFIX "" SUFFIX ".so")
install(TARGETS tribodemplugin LIBRARY DESTINATION lammps_plugins)

# Patch-model physics (tribo_*.h/.cpp) without LAMMPS, for unit tests through ctypes.
# The name must not end in "plugin.so" (LAMMPS would try to load it as a plugin).
add_library(tribodem_physics MODULE
  ${CMAKE_CURRENT_SOURCE_DIR}/tribo_patch_geometry.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/tribo_patch_list.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/tribo_contact_list.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/tribo_coulomb_settings.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/tribo_patch_settings.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/tribo_wall_geometry.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/tribodem_physics_capi.cpp)
target_compile_features(tribodem_physics PRIVATE cxx_std_17)
target_compile_options(tribodem_physics PRIVATE -O3 -Wall -Wextra)
set_target_properties(tribodem_physics PROPERTIES PREFIX "" SUFFIX ".so")
install(TARGETS tribodem_physics LIBRARY DESTINATION lammps_plugins)
