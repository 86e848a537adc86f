# ProxSuite's dense ProxQP is header-only; tools/setup.sh unpacks the headers of the
# `proxsuite` PyPI wheel into ${STRIDE_DEPS_PREFIX}/proxsuite/include -> ProxSuite::dense.
# It needs simde and cereal headers (Debian's libsimde-dev, libcereal-dev).
find_path(ProxSuite_INCLUDE_DIR proxsuite/proxqp/dense/dense.hpp
          HINTS "${STRIDE_DEPS_PREFIX}/proxsuite/include")
find_path(SIMDE_INCLUDE_DIR simde/x86/avx2.h)
find_path(CEREAL_INCLUDE_DIR cereal/cereal.hpp)
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(ProxSuiteHeaders REQUIRED_VARS ProxSuite_INCLUDE_DIR
                                  SIMDE_INCLUDE_DIR CEREAL_INCLUDE_DIR)
if(ProxSuiteHeaders_FOUND AND NOT TARGET ProxSuite::dense)
  add_library(ProxSuite::dense INTERFACE IMPORTED)
  set_target_properties(ProxSuite::dense PROPERTIES
    INTERFACE_SYSTEM_INCLUDE_DIRECTORIES "${ProxSuite_INCLUDE_DIR};${SIMDE_INCLUDE_DIR};${CEREAL_INCLUDE_DIR}"
    INTERFACE_INCLUDE_DIRECTORIES "${ProxSuite_INCLUDE_DIR};${SIMDE_INCLUDE_DIR};${CEREAL_INCLUDE_DIR}"
    INTERFACE_LINK_LIBRARIES "Eigen3::Eigen")
endif()
