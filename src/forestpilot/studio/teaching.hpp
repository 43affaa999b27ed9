// DAgger taught by a person through the studio (`forestpilot dagger --teacher human`).
//
// As in the paper, a person is the expert:
//   iteration 1  the person flies (a demonstration) through the live view, from the keyboard,
//                mouse or gamepad; their commands are the frames' labels (source "human");
//   iteration n  pi_{n-1} flies while the person watches the live view and may take over (those
//                frames are interventions, labelled with the person's commands); then the run
//                waits, printing the page's address and the labelling progress, until the person
//                has relabelled the flight at a third of real time (label_fraction of its frames);
//                then it trains and goes on.
// Everything else is run_dagger()'s: the stages, state.json, --resume (a run stopped while
// waiting continues, days later, where the labels stand). In the simulator the flights are paced
// to real time; a drone flies in real time anyway.
#pragma once

#include <atomic>
#include <string>

#include "forestpilot/dagger/dagger.hpp"
#include "forestpilot/drivers/person_keys.hpp"
#include "forestpilot/studio/live_view.hpp"
#include "forestpilot/studio/server.hpp"

namespace forestpilot::studio {

// The person at the keys (and the page) as a Teacher (control/teacher.hpp): flies demonstrations
// (their commands are the labels), watches every flight and takes over (the frames of a takeover
// are labelled with the person's commands), and relabels the rest afterwards in the page: labels
// of source "human" by `labeller`, written into the recording, not while flying. Made here, not by
// name in the registry: the person comes with the studio. `person` must outlive it.
std::shared_ptr<const Teacher> person_teacher(drivers::PersonAtKeys& person,
                                              const std::string& labeller);

// A FlightRunner flying every spec in turn with the person as teacher (person_teacher()): the
// live view watches, the person is the safety monitor (no expert takes over or labels), specs
// without a pilot (DAgger's first iteration) are flown by the person. `inner` flies the specs (a
// drone's runner); empty = the simulator, paced to real time.
FlightRunner person_runner(drivers::PersonAtKeys& person, LiveView& live,
                           const std::string& labeller, FlightRunner inner = {});

struct TeachOptions {
  double poll_s = 1.0;                      // how often the labels are counted while waiting
  double report_s = 10.0;                   // a progress line at least this often while waiting
  const std::atomic<bool>* stop = nullptr;  // set: stop waiting (the run stays resumable)
};

// Runs DAgger with the person as teacher: options.rollout.teacher is person_teacher(),
// options.runner is wrapped by person_runner() (the studio's live view), and each label stage
// waits for the person, relabelling in `studio`, instead of stopping. Returns the finished run, or
// the pending one when told to stop.
DaggerSummary teach_dagger(DaggerOptions options, StudioServer& studio, LiveView& live,
                           drivers::PersonAtKeys& person, const std::string& labeller,
                           const TeachOptions& teach = {}, const ProgressFn& progress = {});

}  // namespace forestpilot::studio
