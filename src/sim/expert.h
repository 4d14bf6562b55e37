// The scripted expert: a policy with privileged state that solves every task of the suites.
//
// It turns each goal predicate into a stage, in order: on/in → pick the object, carry it over the
// target, lower it and let go; open/closed → hook the drawer's handle (the geom "<drawer>_handle")
// with closed fingers and pull or push it; lifted → pick and hold. Each stage is a list of
// waypoints (approach, descend, grasp, lift, transport, place) planned from the state when the
// stage begins. It moves fast in free space (ExpertParams::fast m per step) and slowly within
// 5 cm of the object or surface it is working at. Over targets under a shelf or lid it carries
// the object just under that ceiling (found with rays), so a policy that flies higher there fails.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include "src/sim/env.h"
#include "src/sim/suite.h"

namespace interp::sim {

struct ExpertParams {
    double fast = 0.012;          // m per step in free space (24 cm/s)
    double slow = 0.004;          // m per step near objects (8 cm/s)
    double transport = 0.16;      // m above the table to carry objects, when nothing is overhead
    double noise = 0.0;           // std of Gaussian noise added to Δx, Δy, Δz (m per step)
    double height_offset = 0.0;   // m added to every carrying height (the bad-policy experiment)
    uint64_t seed = 0;            // noise stream
};

class Expert {
public:
    Expert(const Task& task, ExpertParams params = {});
    // The next action for the env's current state.
    Action act(const Env& env);
    // The last action act() returned, before its noise: the label of a noise-injected (DART)
    // demonstration, whose noisy action is what the env executes.
    const Action& clean_action() const { return clean_; }
    // Index of the goal predicate being worked on (== goal size once every stage has finished).
    size_t stage() const { return stage_; }

private:
    struct Waypoint {
        std::array<double, 3> at{};
        double gripper = -1;   // held during and after the move
        bool careful = false;  // slow within 5 cm of either end
        int dwell = 0;         // steps to wait once there (grasp, release)
        bool needs_grasp = false;  // start only while the object is held, else plan the stage again
    };
    void plan_stage(const Env& env);
    void change_altitude(const Env& env, double height, double gripper);

    const Task& task_;
    ExpertParams params_;
    std::mt19937_64 rng_;
    size_t stage_ = 0;
    std::vector<Waypoint> plan_;
    size_t next_ = 0;
    std::array<double, 3> from_{};
    int dwelt_ = 0, stuck_ = 0, regrasps_ = 0;
    double gripper_ = -1;
    Action clean_;
    double grasp_offset_ = 0;   // tool centre height above the held object's bottom (m)
};

// A policy of uniform random actions (the floor any steering result is compared with).
class RandomPolicy {
public:
    explicit RandomPolicy(uint64_t seed) : rng_(seed) {}
    Action act();

private:
    std::mt19937_64 rng_;
};

}  // namespace interp::sim
