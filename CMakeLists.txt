cmake_minimum_required(VERSION 3.20)
project(tribodem LANGUAGES CXX)

if(CMAKE_SOURCE_DIR STREQUAL CMAKE_BINARY_DIR)
  message(FATAL_ERROR "In-source builds are not allowed; build through `pip install .`")
endif()

add_subdirectory(lammps_plugins)

# Jinja templates ship inside the driver package (driver/render.py finds them there,
# or in the source checkout's templates/ folder).
install(DIRECTORY templates/ DESTINATION driver/templates FILES_MATCHING PATTERN "*.j2")
