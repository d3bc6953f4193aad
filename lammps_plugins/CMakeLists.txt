# Builds tribodemplugin.so against the PyPI `lammps` wheel (docs/architecture.md, "Building"):
# the wheel's CMake package is broken, so find its headers through Python, take MPICH's
# headers from the `mpich` distribution, and link nothing: LAMMPS and MPI symbols resolve
# when the module is loaded into `lmp` or into Python's liblammps.
find_package(Python3 COMPONENTS Interpreter REQUIRED)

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

# The plugin loader compares this string with the running LAMMPS and warns on a mismatch.
execute_process(
  COMMAND ${Python3_EXECUTABLE} -c
  "import importlib.metadata as m, datetime as d; y, mo, da = m.version('lammps').split('.')[:3]; print(d.date(int(y), int(mo), int(da)).strftime('%-d %b %Y'))"
  OUTPUT_VARIABLE LAMMPS_VERSION_STRING OUTPUT_STRIP_TRAILING_WHITESPACE)
message(STATUS "LAMMPS ${LAMMPS_VERSION_STRING}: headers ${LAMMPS_INCLUDE_DIR}; MPI headers ${MPICH_INCLUDE_DIR}")

file(GLOB TRIBODEM_PLUGIN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(tribodemplugin MODULE ${TRIBODEM_PLUGIN_SOURCES})
target_include_directories(tribodemplugin PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${LAMMPS_INCLUDE_DIR} ${MPICH_INCLUDE_DIR})
target_compile_definitions(tribodemplugin PRIVATE LAMMPS_SMALLBIG LAMMPS_VERSION_STRING="${LAMMPS_VERSION_STRING}")
target_compile_features(tribodemplugin PRIVATE cxx_std_17)
target_compile_options(tribodemplugin PRIVATE -O3 -Wall -Wextra -Wno-unused-parameter)
# pair coul/patch: its Coulomb kernel loops vectorise only without errno from sqrt
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/pair_coul_patch.cpp PROPERTIES COMPILE_OPTIONS -fno-math-errno)
# LAMMPS auto-loads files named *plugin.so from LAMMPS_PLUGIN_PATH.
set_target_properties(tribodemplugin PROPERTIES PREFIX "" SUFFIX ".so")
install(TARGETS tribodemplugin LIBRARY DESTINATION lammps_plugins)

# Patch-model physics (tribo_*.h/.cpp) without LAMMPS, for unit tests through ctypes.
# The name must not end in "plugin.so" (LAMMPS would try to load it as a plugin).
add_library(tribodem_physics MODULE
  ${CMAKE_CURRENT_SOURCE_DIR}/tribo_patch_geometry.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/tribo_contact_list.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/tribo_coulomb_settings.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/tribo_patch_settings.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/tribo_wall_geometry.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/tribodem_physics_capi.cpp)
target_compile_features(tribodem_physics PRIVATE cxx_std_17)
target_compile_options(tribodem_physics PRIVATE -O3 -Wall -Wextra)
set_target_properties(tribodem_physics PROPERTIES PREFIX "" SUFFIX ".so")
install(TARGETS tribodem_physics LIBRARY DESTINATION lammps_plugins)
