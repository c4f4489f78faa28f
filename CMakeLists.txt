# The compiled closed loop, defic_arm.native._core: C++ against the headers and libraries of the PyPI wheels
# (libpinocchio, cmeel-eigen, cmeel-boost, libcoal), bound with nanobind, built by scikit-build-core from
# pyproject.toml. The C++ compiler is optional: without one the package installs on its Python path.
cmake_minimum_required(VERSION 3.19...3.31)  # 3.19: COMMAND_ERROR_IS_FATAL
project(defic_arm_native LANGUAGES NONE)       # NONE: a missing compiler is not an error

option(DEFIC_ARM_BUILD_NATIVE "Build the compiled closed loop defic_arm.native._core" ON)
option(DEFIC_ARM_UNITY "Parse Pinocchio's headers once for the model and dynamics units (less memory)" ON)
option(DEFIC_ARM_NOSTRIP "Keep the symbols (to profile)" OFF)

include(CheckLanguage)
check_language(CXX)
if(NOT DEFIC_ARM_BUILD_NATIVE OR NOT CMAKE_CXX_COMPILER)
  message(WARNING "defic_arm: no C++ compiler found (or DEFIC_ARM_BUILD_NATIVE=OFF): installing the Python "
                  "path only (defic_arm.native.status() says so at run time).")
  return()  # nothing to install: the wheel holds the Python sources only
endif()
enable_language(CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

# Two cores here: ninja's default (cores + 2) runs four compilers of up to 1.6 GB each. One job per core.
cmake_host_system_information(RESULT _ncores QUERY NUMBER_OF_LOGICAL_CORES)
set_property(GLOBAL APPEND PROPERTY JOB_POOLS defic_compile=${_ncores})
set(CMAKE_JOB_POOL_COMPILE defic_compile)

find_package(Python 3.10 REQUIRED COMPONENTS Interpreter Development.Module)

# The cmeel wheels install a CMake prefix at <site-packages>/cmeel.prefix. In pip's isolated build the build
# requirements live in an overlay site dir on sys.path: ask the interpreter for every such prefix.
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c
    "import os,sys; print(';'.join(dict.fromkeys(os.path.join(p,'cmeel.prefix').replace(os.sep,'/') for p in sys.path if os.path.isdir(os.path.join(p,'cmeel.prefix')))))"
  OUTPUT_VARIABLE DEFIC_CMEEL_PREFIXES OUTPUT_STRIP_TRAILING_WHITESPACE
  COMMAND_ERROR_IS_FATAL ANY)
message(STATUS "defic_arm: cmeel prefixes: ${DEFIC_CMEEL_PREFIXES}")
list(PREPEND CMAKE_PREFIX_PATH ${DEFIC_CMEEL_PREFIXES})
set(Boost_NO_WARN_NEW_VERSIONS ON)

find_package(pinocchio 4.1 CONFIG REQUIRED)  # finds coal (libcoal) as one of its dependencies
find_package(nanobind CONFIG REQUIRED)
message(STATUS "defic_arm: pinocchio ${pinocchio_VERSION} from ${pinocchio_DIR}")

# One translation unit per concern. Only model.cpp, dynamics.cpp and frame_jacobian.cpp see Pinocchio's headers (its algorithms
# come from libpinocchio_default's explicit instantiations), only mesh.cpp sees coal's, and module.cpp is the
# only one that sees nanobind's: the plant, the laws and the loop are Eigen alone.
set(_nb_options NB_STATIC NOMINSIZE)
if(DEFIC_ARM_NOSTRIP)
  list(APPEND _nb_options NOSTRIP)
endif()
nanobind_add_module(_core ${_nb_options}
  cpp/model.cpp       # the model handed over as data: boost.serialization of pinocchio::Model
  cpp/dynamics.cpp    # the Pinocchio calls (extern templates of libpinocchio_default)
  cpp/frame_jacobian.cpp  # computeFrameJacobian, the library's (it sees the declaration only)
  cpp/surfaces.cpp    # plane, sphere, cylinder, box; signs and normals of defic_arm.surfaces
  cpp/mesh.cpp        # triangle meshes: coal::distance, as defic_arm/surfaces/mesh.py
  cpp/plant.cpp       # contact, joint stops, friction, disturbances, the sensor, semi-implicit Euler
  cpp/laws.cpp        # fic, fic_ad, defic, defic_aux, defic_ad, none, and the motion task
  cpp/loop.cpp        # the closed loop, the log, batches over threads, timings
  cpp/module.cpp)     # nanobind bindings
# pinocchio_default: headers, libpinocchio_default.so and its compile definitions (the template
# instantiations among them), without the parsers, OpenMP or urdfdom that pinocchio::pinocchio would add.
target_link_libraries(_core PRIVATE pinocchio::pinocchio_default coal::coal)
target_compile_definitions(_core PRIVATE DEFIC_PINOCCHIO_VERSION="${pinocchio_VERSION}")
# IEEE arithmetic as written: no fused multiply-adds (the Python reference has none), no fast-math.
target_compile_options(_core PRIVATE -ffp-contract=off -fno-fast-math)

if(DEFIC_ARM_UNITY)
  set_target_properties(_core PROPERTIES UNITY_BUILD ON UNITY_BUILD_MODE GROUP)
  set_source_files_properties(cpp/model.cpp cpp/dynamics.cpp PROPERTIES UNITY_GROUP pinocchio)
endif()

# At run time libpinocchio_default.so, libboost_serialization and libcoal.so are in
# <site-packages>/cmeel.prefix/lib, two levels above <site-packages>/defic_arm/native/_core*.so.
set_target_properties(_core PROPERTIES INSTALL_RPATH "$ORIGIN/../../cmeel.prefix/lib")

configure_file(cpp/_build_info.py.in "${CMAKE_CURRENT_BINARY_DIR}/_build_info.py" @ONLY)
install(TARGETS _core LIBRARY DESTINATION defic_arm/native)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/_build_info.py" DESTINATION defic_arm/native)
