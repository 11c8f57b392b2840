# Compiled planning core of harvest_plan: harvest_plan._core._ext (nanobind).
#
# Two worlds meet here and must not share a translation unit:
#  - Pinocchio + Coal from the pip wheels (cmeel prefix, Boost 1.90), used by src/cpp/world.cpp
#    and src/cpp/checker_state.cpp;
#  - OMPL from Debian's libompl-dev (Boost 1.74 headers under /usr/include), src/cpp/planner.cpp.
# They talk through plain C++ types (world.hpp, planner.hpp); bindings.cpp includes neither.
cmake_minimum_required(VERSION 3.18)
project(harvest_plan_core LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

find_package(Python 3.11 REQUIRED COMPONENTS Interpreter Development.Module)

# --- cmeel prefix (pip Pinocchio/Coal/Boost) ----------------------------------------------------
execute_process(
  COMMAND "${Python_EXECUTABLE}" -c
          "import pathlib, sysconfig; print(pathlib.Path(sysconfig.get_paths()['purelib'], 'cmeel.prefix'))"
  OUTPUT_VARIABLE HP_CMEEL_PREFIX OUTPUT_STRIP_TRAILING_WHITESPACE COMMAND_ERROR_IS_FATAL ANY)
if(NOT EXISTS "${HP_CMEEL_PREFIX}/lib/cmake/pinocchio")
  message(FATAL_ERROR "pinocchio's CMake files not found under ${HP_CMEEL_PREFIX}: "
                      "pip install pin==4.1.0 coal==3.0.3 cmeel-urdfdom-headers into this Python")
endif()
list(PREPEND CMAKE_PREFIX_PATH "${HP_CMEEL_PREFIX}")
find_package(pinocchio REQUIRED)
find_package(coal REQUIRED)
find_package(Threads REQUIRED)

# --- Debian OMPL + Eigen --------------------------------------------------------------------------
find_package(PkgConfig REQUIRED)
pkg_check_modules(HP_OMPL REQUIRED ompl)
pkg_check_modules(HP_EIGEN REQUIRED eigen3)
# Link libompl.so alone: its exported CMake/pkg-config Boost libraries are not all installed.
find_library(HP_OMPL_LIBRARY NAMES ompl HINTS ${HP_OMPL_LIBRARY_DIRS} REQUIRED NO_CMAKE_PATH
             NO_CMAKE_ENVIRONMENT_PATH)

# --- nanobind -------------------------------------------------------------------------------------
execute_process(COMMAND "${Python_EXECUTABLE}" -m nanobind --cmake_dir
                OUTPUT_VARIABLE nanobind_ROOT OUTPUT_STRIP_TRAILING_WHITESPACE
                COMMAND_ERROR_IS_FATAL ANY)
find_package(nanobind CONFIG REQUIRED)

# Collision world and its checkers (Pinocchio + Coal only).
add_library(hp_world OBJECT src/cpp/world.cpp src/cpp/checker_state.cpp src/cpp/capsule_layer.cpp
                            src/cpp/sphere_tree.cpp src/cpp/tree_cache.cpp
                            src/cpp/chain_kinematics.cpp src/cpp/joint_table.cpp
                            src/cpp/pair_tables.cpp)
target_compile_features(hp_world PRIVATE cxx_std_17)
target_link_libraries(hp_world PUBLIC pinocchio::pinocchio coal::coal Threads::Threads)
# The capsule layer's loops vectorise only when the compiler may evaluate both sides of a
# select (no floating-point traps are relied on anywhere): check with -fopt-info-vec.
if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set_source_files_properties(src/cpp/capsule_layer.cpp src/cpp/sphere_tree.cpp PROPERTIES
                              COMPILE_OPTIONS "-fno-trapping-math")
endif()

# OMPL planners (Debian headers only; no cmeel include directory may reach this target).
add_library(hp_ompl OBJECT src/cpp/planner.cpp)
target_compile_features(hp_ompl PRIVATE cxx_std_20)
target_include_directories(hp_ompl SYSTEM PRIVATE ${HP_OMPL_INCLUDE_DIRS} ${HP_EIGEN_INCLUDE_DIRS})

# The module exports only its init function: the core's own symbols are hidden, so calls
# between them bind locally (no PLT stub, and the compiler may inline them; -fPIC code with
# default visibility must assume any of them can be interposed at load time).
set_target_properties(hp_world hp_ompl PROPERTIES CXX_VISIBILITY_PRESET hidden
                                                  VISIBILITY_INLINES_HIDDEN ON)

nanobind_add_module(_ext NB_STATIC src/cpp/bindings.cpp)
target_compile_features(_ext PRIVATE cxx_std_17)
target_link_libraries(_ext PRIVATE hp_world hp_ompl ${HP_OMPL_LIBRARY})

# Find the pip shared libraries at run time both from this build and from an installed wheel
# (site-packages/harvest_plan/_core/ -> site-packages/cmeel.prefix/lib).
set_target_properties(_ext PROPERTIES
  BUILD_RPATH "${HP_CMEEL_PREFIX}/lib"
  INSTALL_RPATH "$ORIGIN/../../cmeel.prefix/lib;${HP_CMEEL_PREFIX}/lib")

# Every output stays in the build tree (build/{wheel_tag}, pyproject.toml); the wheel and the
# editable install both take the module from install() below.
set(HP_CORE_OUT "${CMAKE_CURRENT_BINARY_DIR}")

# Type stubs generated from the built module (never hand-kept; git-ignored).
nanobind_add_stub(_ext_stub MODULE _ext OUTPUT "${HP_CORE_OUT}/_ext.pyi"
                  PYTHON_PATH "${HP_CORE_OUT}" DEPENDS _ext)

install(TARGETS _ext LIBRARY DESTINATION harvest_plan/_core)
install(FILES "${HP_CORE_OUT}/_ext.pyi" DESTINATION harvest_plan/_core)

# The robot description ships inside the wheel (an installed package has no repository
# root); harvest_plan.paths.urdf_dir() looks there when the checkout's urdf/ is absent.
install(FILES "${CMAKE_SOURCE_DIR}/urdf/dual_arm.urdf" "${CMAKE_SOURCE_DIR}/urdf/dual_arm.srdf"
        DESTINATION harvest_plan/_data/urdf)
install(DIRECTORY "${CMAKE_SOURCE_DIR}/urdf/capsules" DESTINATION harvest_plan/_data/urdf
        FILES_MATCHING PATTERN "*.json")
