# Open MPI's C interface, called from C++ (its deprecated C++ bindings are left out)
set(MPI_CXX_SKIP_MPICXX ON)
find_package(MPI REQUIRED COMPONENTS CXX)
forestpilot_layer(cluster
  SOURCES
    mpi_team.cpp
  PUBLIC_DEPS
    forestpilot::core
  PRIVATE_DEPS
    MPI::MPI_CXX
)
