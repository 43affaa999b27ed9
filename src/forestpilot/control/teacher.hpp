// The teacher interface: says what the pilot in control should have done.
//
// Teachers are the simulated expert (labels every frame while flying, takes over before a
// collision, flies demonstrations), a person in the studio (flies demonstrations, watches and
// takes over, relabels each flight afterwards at a third of real time) and any other source that
// writes labels into a recording later (another program, a second person). DAgger learns from a
// teacher's labels and never names the class behind it: it takes a teacher made by name in the
// registry (dagger/teachers.hpp) and asks only what this interface tells.
//
// A Teacher is the fixed description (its settings, shared by every flight and thread); for each
// flight it makes a FlightTeacher, the part with state (an expert's memory of obstacles), bound to
// the vehicle flown. What a teacher may see is what the vehicle offers: the frame and navdata of
// each step (PilotInput) and the vehicle's ground truth when it has one (Vehicle::ground_truth(),
// control/ground_truth.hpp); a teacher that needs more (the simulated expert plans over the
// simulator's whole state) checks the vehicle it is given and declines another (teach() returns
// null), so that a real drone is never taught by a simulator it does not have.
//
// Labels are recorded under the teacher's label_source() (the recordings' labels.source, e.g.
// "expert", "human") and labeller() (labels.labeller, e.g. a person's name). labels_online() says
// whether they come while flying (every step; policy selection then scores on the flight
// results) or only afterwards, written into the recording (the run's label stage waits for them,
// and a policy's score is read back from its recording once they are there).
//
// The header is interface only, so that `experts` (the simulated expert), `studio` (the person)
// and a test implement it without linking the control loop.
#pragma once

#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "forestpilot/control/controller.hpp"
#include "forestpilot/control/pilot.hpp"
#include "forestpilot/control/vehicle.hpp"

namespace forestpilot {

// What a teacher is given for one flight.
struct TeacherContext {
  Vehicle& vehicle;        // the vehicle as built (the simulator's SimVehicle, a drone), not paced
  std::uint64_t seed = 0;  // the flight's seed (RolloutSpec::seed): the teacher's draws derive
                           // from it, so a flight replays exactly
};

// The teacher of one flight. Its pilots and monitor live as long as it does; fly() asks them in
// the flight's one thread.
class FlightTeacher {
 public:
  virtual ~FlightTeacher() = default;
  // Says at every step what should have been done (the label), while another pilot flies; null
  // when the teacher labels only afterwards.
  virtual Pilot* labeller() = 0;
  // Flies a demonstration (a flight without a pilot of its own: DAgger's first iteration,
  // behaviour cloning); its commands are then the labels. Null when it cannot fly.
  virtual Pilot* demonstrator() = 0;
  // The safety monitor over `flying` (the pilot in control, the demonstrator itself in a
  // demonstration): takes over before a collision. Null when it does not watch that pilot.
  virtual SafetyMonitor* monitor(const Pilot& flying) = 0;
};

class Teacher {
 public:
  virtual ~Teacher() = default;
  // Its name in the registry ("expert").
  virtual std::string name() const = 0;
  // The source its labels are recorded under ("expert", "human"), and who gives them (a person's
  // name; "" when nobody in particular).
  virtual std::string label_source() const = 0;
  virtual std::string labeller() const { return ""; }
  // True when it labels while flying; false when its labels are written into the recordings
  // afterwards.
  virtual bool labels_online() const = 0;
  // True when it may act as safety monitor (FlightTeacher::monitor gives one).
  virtual bool takes_over() const = 0;
  // True when it reads the simulator's obstacle-id buffers (SimOptions::render_ids): the
  // simulated expert that knows what the camera shows. False for every teacher but that one.
  virtual bool needs_obstacle_ids() const { return false; }
  // The settings that must not change when a run resumes ({"name": ..., "settings": ...}).
  virtual nlohmann::json fingerprint() const = 0;
  // Its teacher of one flight on `context.vehicle`; null when it cannot teach on that vehicle
  // (the simulated expert on a drone). Throws forestpilot::Error when its settings cannot fly.
  virtual std::unique_ptr<FlightTeacher> teach(const TeacherContext& context) const = 0;
};

}  // namespace forestpilot
