// Open MPI's ranks as a Team (core/team.hpp): the one layer that links MPI.
//
//     mpirun -np 4 forestpilot dagger ...       // or srun under Slurm (docs/cluster.md)
//
// process_team() is the run's team: MPI's world when the process was started by mpirun or srun
// (their environment says so), otherwise solo_team(); without mpirun nothing initializes MPI and
// everything runs as in one process. MPI is called from the main thread only (its threads fly and
// accumulate). Messages larger than MPI's int count go in pieces.
#pragma once

#include "forestpilot/core/team.hpp"

namespace forestpilot {

// True when this process is one rank of a job started by mpirun or srun.
bool launched_by_mpi();

// The run's team (initializes MPI on first call when launched_by_mpi(); finalized at exit).
// Throws forestpilot::Error when MPI cannot start.
const Team& process_team();

}  // namespace forestpilot
