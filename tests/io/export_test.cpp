#include "dloplan/io/export.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "dloplan/common/error.hpp"
#include "dloplan/io/trajectory.hpp"
#include "dloplan/model/polyline.hpp"
#include "dloplan/problem/ensemble.hpp"

namespace dloplan {
namespace {

constexpr double kDt = 1e-3;

// A straight rope of 10 masses along x, 2 cm apart, resting.
RodSystem straightRope() {
  return restingSystem(RodMaterial{},
                       polylineFromAngles(Eigen::Vector2d(-0.09, 0.0), Eigen::VectorXd::Zero(9),
                                          Eigen::VectorXd::Constant(9, 0.02)));
}

// Constant twist (vx, vy, ω) for every gripper of every step, plus a little cubic wiggle so the
// motion is not trivially linear.
Eigen::VectorXd constantTwist(const ControlSchedule& schedule, double vx, double vy, double omega) {
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(schedule.parameterCount());
  const double twist[3] = {vx, vy, omega};
  for (int k = 0; k < schedule.numSteps(); ++k) {
    for (int g = 0; g < schedule.numGrippers(k); ++g) {
      for (int c = 0; c < 3; ++c) {
        for (int j = 0; j < schedule.pieces(); ++j) {
          const int at = schedule.offset(k, g, c, j);
          theta(at) = twist[c];
          theta(at + 2) = 0.1 * twist[c] * (k + 1);
          theta(at + 3) = -0.1 * twist[c] * (g + 1);
        }
      }
    }
  }
  return theta;
}

double angleDifference(double a, double b) {
  return std::remainder(a - b, 2.0 * M_PI);
}

struct Case {
  RodSystem rope = straightRope();
  SymplecticEuler integrator{kDt};
};

// The exported poses are the simulated trajectory's gripper poses at the same instants.
void expectMatchesTrajectory(const GripperExport& exported, const Trajectory& trajectory,
                             const ControlSchedule& schedule) {
  for (const GripperMotion& m : exported.grippers) {
    ASSERT_FALSE(m.samples.empty());
    for (const GripperSample& s : m.samples) {
      ASSERT_LT(static_cast<std::size_t>(s.time_step), trajectory.frames.size());
      const Trajectory::Frame& frame = trajectory.frames[static_cast<std::size_t>(s.time_step)];
      EXPECT_NEAR(s.time, frame.time, 1e-12);
      Eigen::Vector2d position;
      double angle = 0.0;
      if (s.time_step == m.samples.front().time_step) {
        // The grasp instant: the frame lists the grippers that moved the rope into it (the
        // previous step's); the grasped pair is where the rope is.
        const Eigen::Vector2d a = frame.positions.col(m.point);
        const Eigen::Vector2d b = frame.positions.col(m.point + 1);
        position = 0.5 * (a + b);
        angle = std::atan2(b.y() - a.y(), b.x() - a.x());
      } else {
        ASSERT_EQ(frame.step, m.step) << "t = " << s.time;
        ASSERT_EQ(frame.grippers.size(), static_cast<std::size_t>(schedule.numGrippers(m.step)));
        const Trajectory::GripperPose& pose = frame.grippers[static_cast<std::size_t>(m.gripper)];
        ASSERT_EQ(pose.point, m.point);
        position = pose.position;
        angle = pose.angle;
      }
      EXPECT_NEAR((s.position - position).norm(), 0.0, 1e-9) << "step " << m.step << " t = " << s.time;
      EXPECT_NEAR(angleDifference(s.theta, angle), 0.0, 1e-9) << "step " << m.step << " t = " << s.time;
    }
  }
}

TEST(Export, PosesAtTheSampleTimesAreTheSimulatedTrajectorysGripperPoses) {
  const Case c;
  const ControlSchedule schedule({GraspStep{{0}}, GraspStep{{8}}, GraspStep{{4}}}, 0.25, 2, kDt, 0.05);
  const Eigen::VectorXd theta = constantTwist(schedule, 0.05, -0.03, 0.4);
  const GripperExport exported =
      exportGrippers(c.integrator, c.rope.rod, c.rope.initial, schedule, theta, 100.0);
  const Trajectory trajectory =
      recordTrajectory(c.integrator, c.rope.rod, c.rope.initial, schedule, theta, 1);
  ASSERT_FALSE(exported.diverged);
  ASSERT_EQ(trajectory.frames.size(), static_cast<std::size_t>(schedule.numTimeSteps() + 1));
  ASSERT_EQ(exported.grippers.size(), 3U);
  // 25 samples per 0.25 s step, both ends included.
  for (const GripperMotion& m : exported.grippers) EXPECT_EQ(m.samples.size(), 26U);
  expectMatchesTrajectory(exported, trajectory, schedule);
  EXPECT_DOUBLE_EQ(exported.final_time, 0.8);
  EXPECT_EQ(exported.dt, kDt);
  EXPECT_EQ(exported.rate, 100.0);
}

TEST(Export, BimanualPosesMatchTheTrajectoryToo) {
  const Case c;
  const ControlSchedule schedule({GraspStep{{0, 8}}, GraspStep{{3}}}, 0.2, 1, kDt);
  const Eigen::VectorXd theta = constantTwist(schedule, 0.02, 0.04, -0.5);
  const GripperExport exported =
      exportGrippers(c.integrator, c.rope.rod, c.rope.initial, schedule, theta, 50.0);
  const Trajectory trajectory =
      recordTrajectory(c.integrator, c.rope.rod, c.rope.initial, schedule, theta, 1);
  ASSERT_EQ(exported.grippers.size(), 3U);
  expectMatchesTrajectory(exported, trajectory, schedule);
}

// (step, gripper, point, event) of every event sample, and its time.
struct EventAt {
  double time;
  int step;
  int gripper;
  int point;
  GripperSample::Event event;
};
std::vector<EventAt> eventsOf(const GripperExport& exported) {
  std::vector<EventAt> events;
  for (const GripperMotion& m : exported.grippers) {
    for (const GripperSample& s : m.samples) {
      if (s.event != GripperSample::Event::kNone)
        events.push_back({s.time, m.step, m.gripper, m.point, s.event});
    }
  }
  return events;
}

TEST(Export, ThreeStepSingleGripperPlanGraspsAndReleasesAtTheStepBoundaries) {
  const Case c;
  const ControlSchedule schedule({GraspStep{{0}}, GraspStep{{8}}, GraspStep{{4}}}, 0.25, 2, kDt, 0.1);
  const GripperExport exported = exportGrippers(c.integrator, c.rope.rod, c.rope.initial, schedule,
                                                constantTwist(schedule, 0.02, 0.0, 0.0), 100.0);
  const std::vector<EventAt> events = eventsOf(exported);
  ASSERT_EQ(events.size(), 6U);
  const int points[3] = {0, 8, 4};
  for (int k = 0; k < 3; ++k) {
    const EventAt& grasp = events[static_cast<std::size_t>(2 * k)];
    const EventAt& release = events[static_cast<std::size_t>(2 * k + 1)];
    EXPECT_EQ(grasp.event, GripperSample::Event::kGrasp);
    EXPECT_EQ(release.event, GripperSample::Event::kRelease);
    EXPECT_EQ(grasp.step, k);
    EXPECT_EQ(release.step, k);
    EXPECT_EQ(grasp.point, points[k]);
    EXPECT_EQ(grasp.gripper, 0);
    EXPECT_EQ(grasp.time, 0.25 * k);
    EXPECT_EQ(release.time, 0.25 * (k + 1));
    const GripperMotion& m = exported.grippers[static_cast<std::size_t>(k)];
    EXPECT_EQ(m.grasp_time, 0.25 * k);
    EXPECT_EQ(m.release_time, 0.25 * (k + 1));
    EXPECT_EQ(m.samples.front().event, GripperSample::Event::kGrasp);
    EXPECT_EQ(m.samples.back().event, GripperSample::Event::kRelease);
    for (std::size_t i = 1; i + 1 < m.samples.size(); ++i)
      EXPECT_EQ(m.samples[i].event, GripperSample::Event::kNone);
  }
  EXPECT_DOUBLE_EQ(exported.final_time, 0.85);  // the settle time has no gripper
}

TEST(Export, StepsOfTheirOwnDurationsGraspAndReleaseAtTheirOwnBoundaries) {
  const Case c;
  const ControlSchedule schedule({GraspStep{{0}}, GraspStep{{8}}, GraspStep{{4}}},
                                 std::vector<double>{0.2, 0.35, 0.1}, 2, kDt, 0.05);
  const GripperExport exported = exportGrippers(c.integrator, c.rope.rod, c.rope.initial, schedule,
                                                constantTwist(schedule, 0.02, 0.0, 0.0), 100.0);
  const double starts[4] = {0.0, 0.2, 0.55, 0.65};
  ASSERT_EQ(exported.grippers.size(), 3U);
  for (int k = 0; k < 3; ++k) {
    const GripperMotion& m = exported.grippers[static_cast<std::size_t>(k)];
    EXPECT_DOUBLE_EQ(m.grasp_time, starts[k]);
    EXPECT_DOUBLE_EQ(m.release_time, starts[k + 1]);
    EXPECT_DOUBLE_EQ(m.samples.front().time, starts[k]);
    EXPECT_DOUBLE_EQ(m.samples.back().time, starts[k + 1]);
    EXPECT_EQ(m.samples.back().event, GripperSample::Event::kRelease);
    // 100 Hz: a sample every 10 ms of the step, both ends included.
    EXPECT_EQ(m.samples.size(),
              static_cast<std::size_t>(std::lround((starts[k + 1] - starts[k]) / 0.01)) + 1);
  }
  EXPECT_DOUBLE_EQ(exported.final_time, 0.7);
}

TEST(Export, BimanualPlanGraspsAndReleasesBothGrippersTogether) {
  const Case c;
  const ControlSchedule schedule({GraspStep{{2}}, GraspStep{{0, 8}}, GraspStep{{5}}}, 0.3, 1, kDt);
  const GripperExport exported = exportGrippers(c.integrator, c.rope.rod, c.rope.initial, schedule,
                                                constantTwist(schedule, 0.0, 0.02, 0.1), 100.0);
  ASSERT_EQ(exported.grippers.size(), 4U);
  const GripperMotion& left = exported.grippers[1];
  const GripperMotion& right = exported.grippers[2];
  EXPECT_EQ(left.step, 1);
  EXPECT_EQ(left.gripper, 0);
  EXPECT_EQ(left.point, 0);
  EXPECT_EQ(right.step, 1);
  EXPECT_EQ(right.gripper, 1);
  EXPECT_EQ(right.point, 8);
  ASSERT_EQ(left.samples.size(), right.samples.size());
  for (std::size_t i = 0; i < left.samples.size(); ++i) {
    EXPECT_EQ(left.samples[i].time, right.samples[i].time);
    EXPECT_EQ(left.samples[i].event, right.samples[i].event);
  }
  EXPECT_EQ(left.samples.front().time, 0.3);
  EXPECT_EQ(left.samples.front().event, GripperSample::Event::kGrasp);
  EXPECT_DOUBLE_EQ(left.samples.back().time, 0.6);
  EXPECT_EQ(left.samples.back().event, GripperSample::Event::kRelease);
  const std::vector<EventAt> events = eventsOf(exported);
  ASSERT_EQ(events.size(), 8U);
  int grasps_at_03 = 0;
  for (const EventAt& e : events) {
    if (e.event == GripperSample::Event::kGrasp && e.time == 0.3) ++grasps_at_03;
  }
  EXPECT_EQ(grasps_at_03, 2);
}

TEST(Export, ARateThatDoesNotDivideTheStepSamplesTheNearestStepAndKeepsTheEvents) {
  const Case c;
  const ControlSchedule schedule({GraspStep{{0}}, GraspStep{{8}}}, 0.25, 1, kDt);
  const double rate = 30.0;  // 33.3 simulation steps per sample
  const GripperExport exported = exportGrippers(c.integrator, c.rope.rod, c.rope.initial, schedule,
                                                constantTwist(schedule, 0.02, 0.0, 0.0), rate);
  const Trajectory trajectory = recordTrajectory(c.integrator, c.rope.rod, c.rope.initial, schedule,
                                                 constantTwist(schedule, 0.02, 0.0, 0.0), 1);
  expectMatchesTrajectory(exported, trajectory, schedule);
  for (const GripperMotion& m : exported.grippers) {
    EXPECT_EQ(m.samples.front().time, m.grasp_time);
    EXPECT_EQ(m.samples.back().time, m.release_time);
    for (const GripperSample& s : m.samples) {
      if (s.event != GripperSample::Event::kNone) continue;
      const double j = std::round(s.time * rate);
      EXPECT_LE(std::abs(s.time - j / rate), 0.5 * kDt + 1e-12) << s.time;
    }
  }
  // 0, 0.033, 0.067, …, 0.233 and the release at 0.25.
  EXPECT_EQ(exported.grippers[0].samples.size(), 9U);
  EXPECT_DOUBLE_EQ(exported.grippers[0].samples[1].time, 0.033);
  EXPECT_DOUBLE_EQ(exported.grippers[0].samples[2].time, 0.067);
  // Step 1 starts at 0.25: the next grid point is 8/30 = 0.2667 s.
  EXPECT_DOUBLE_EQ(exported.grippers[1].samples[1].time, 0.267);
}

TEST(Export, ThetaIsUnwrappedContinuouslyWithinAGrasp) {
  const Case c;
  // ω = 6 rad/s for 1 s turns the end pair past ±π.
  const ControlSchedule schedule({GraspStep{{0}}}, 1.0, 1, kDt);
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(schedule.parameterCount());
  theta(schedule.offset(0, 0, 2, 0)) = 6.0;
  const GripperExport exported =
      exportGrippers(c.integrator, c.rope.rod, c.rope.initial, schedule, theta, 10.0);
  const std::vector<GripperSample>& s = exported.grippers[0].samples;
  ASSERT_EQ(s.size(), 11U);
  for (std::size_t i = 1; i < s.size(); ++i) EXPECT_NEAR(s[i].theta - s[i - 1].theta, 0.6, 1e-6);
  EXPECT_NEAR(s.back().theta, 6.0, 1e-6);
}

TEST(Export, RateMustBePositiveAndAtMostTheSimulationRate) {
  const Case c;
  const ControlSchedule schedule({GraspStep{{0}}}, 0.1, 1, kDt);
  const Eigen::VectorXd theta = Eigen::VectorXd::Zero(schedule.parameterCount());
  for (const double rate : {0.0, -5.0, 1000.5, std::nan("")}) {
    try {
      (void)exportGrippers(c.integrator, c.rope.rod, c.rope.initial, schedule, theta, rate, "--rate");
      ADD_FAILURE() << "rate " << rate << " accepted";
    } catch (const InputError& e) {
      EXPECT_EQ(e.field(), "--rate") << e.what();
    }
  }
  // Exactly 1/dt: every simulation step.
  const GripperExport every =
      exportGrippers(c.integrator, c.rope.rod, c.rope.initial, schedule, theta, 1000.0, "--rate");
  EXPECT_EQ(every.grippers[0].samples.size(), 101U);
}

std::vector<std::string> split(const std::string& line, char sep) {
  std::vector<std::string> parts;
  std::string part;
  std::istringstream in(line);
  while (std::getline(in, part, sep)) parts.push_back(part);
  if (!line.empty() && line.back() == sep) parts.emplace_back();
  return parts;
}

TEST(Export, CsvParsesBackToTheSamplesInTimeOrder) {
  const Case c;
  const ControlSchedule schedule({GraspStep{{0, 8}}, GraspStep{{4}}}, 0.1, 1, kDt);
  const GripperExport exported = exportGrippers(c.integrator, c.rope.rod, c.rope.initial, schedule,
                                                constantTwist(schedule, 0.03, 0.01, 0.2), 100.0);
  const std::string csv = exportToCsv(exported);
  std::istringstream in(csv);
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  EXPECT_EQ(line, "time,gripper,step,point,event,x,y,theta");
  std::size_t rows = 0;
  double last_time = -1.0;
  std::vector<std::size_t> seen(exported.grippers.size(), 0);
  while (std::getline(in, line)) {
    const std::vector<std::string> f = split(line, ',');
    ASSERT_EQ(f.size(), 8U) << line;
    const double time = std::stod(f[0]);
    const int gripper = std::stoi(f[1]);
    const int step = std::stoi(f[2]);
    EXPECT_GE(time, last_time);
    last_time = time;
    std::size_t index = 0;
    while (index < exported.grippers.size() &&
           !(exported.grippers[index].step == step && exported.grippers[index].gripper == gripper))
      ++index;
    ASSERT_LT(index, exported.grippers.size()) << line;
    const GripperMotion& m = exported.grippers[index];
    ASSERT_LT(seen[index], m.samples.size());
    const GripperSample& s = m.samples[seen[index]++];
    EXPECT_EQ(std::stoi(f[3]), m.point);
    EXPECT_EQ(time, s.time);
    const char* event = s.event == GripperSample::Event::kGrasp     ? "grasp"
                        : s.event == GripperSample::Event::kRelease ? "release"
                                                                    : "";
    EXPECT_EQ(f[4], event);
    EXPECT_EQ(std::stod(f[5]), s.position.x());
    EXPECT_EQ(std::stod(f[6]), s.position.y());
    EXPECT_EQ(std::stod(f[7]), s.theta);
    ++rows;
  }
  std::size_t total = 0;
  for (std::size_t i = 0; i < seen.size(); ++i) {
    EXPECT_EQ(seen[i], exported.grippers[i].samples.size());
    total += exported.grippers[i].samples.size();
  }
  EXPECT_EQ(rows, total);
}

TEST(Export, JsonHasTheDocumentedStructure) {
  const Case c;
  const ControlSchedule schedule({GraspStep{{0, 8}}, GraspStep{{4}}}, 0.1, 1, kDt);
  const GripperExport exported = exportGrippers(c.integrator, c.rope.rod, c.rope.initial, schedule,
                                                constantTwist(schedule, 0.03, 0.01, 0.2), 100.0);
  const nlohmann::json j = nlohmann::json::parse(exportToJson(exported));
  EXPECT_EQ(j["rate"].get<double>(), 100.0);
  EXPECT_EQ(j["dt"].get<double>(), kDt);
  EXPECT_EQ(j["frame"], "task");
  EXPECT_EQ(j["units"]["position"], "m");
  ASSERT_EQ(j["grippers"].size(), 3U);
  const nlohmann::json& g = j["grippers"][1];
  EXPECT_EQ(g["step"], 0);
  EXPECT_EQ(g["gripper"], 1);
  EXPECT_EQ(g["point"], 8);
  ASSERT_EQ(g["samples"].size(), exported.grippers[1].samples.size());
  EXPECT_EQ(g["samples"][3]["x"].get<double>(), exported.grippers[1].samples[3].position.x());
  EXPECT_EQ(g["samples"][3]["theta"].get<double>(), exported.grippers[1].samples[3].theta);
  ASSERT_EQ(j["events"].size(), 6U);
  EXPECT_EQ(j["events"][0]["event"], "grasp");
  EXPECT_EQ(j["events"][2]["event"], "release");  // step 0's releases before step 1's grasp
  EXPECT_EQ(j["events"][4]["event"], "grasp");
  EXPECT_EQ(j["events"][4]["step"], 1);
}

TEST(Export, FormatComesFromTheExtension) {
  EXPECT_EQ(exportFormatFor("a/g.csv"), ExportFormat::kCsv);
  EXPECT_EQ(exportFormatFor("g.JSON"), ExportFormat::kJson);
  try {
    (void)exportFormatFor("g.txt", "-o");
    ADD_FAILURE() << "g.txt accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "-o");
  }
}

// ---- limits ---------------------------------------------------------------------------

TEST(ExportLimits, SpeedAboveTheLimitIsReportedWithGripperTimeAndValue) {
  const Case c;
  const ControlSchedule schedule({GraspStep{{0}}, GraspStep{{8}}}, 0.2, 1, kDt);
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(schedule.parameterCount());
  // Step 1 drags point 8 at 0.5 m/s along y; step 0 stays at 0.1 m/s.
  theta(schedule.offset(0, 0, 0, 0)) = 0.1;
  theta(schedule.offset(1, 0, 1, 0)) = 0.5;
  RobotLimits limits;
  limits.max_speed = 0.4;
  const std::vector<LimitViolation> v =
      checkLimits(c.integrator, c.rope.rod, c.rope.initial, schedule, theta, limits, {});
  ASSERT_EQ(v.size(), 1U);
  EXPECT_EQ(v[0].kind, LimitKind::kSpeed);
  EXPECT_EQ(v[0].step, 1);
  EXPECT_EQ(v[0].gripper, 0);
  EXPECT_EQ(v[0].point, 8);
  EXPECT_NEAR(v[0].value, 0.5, 1e-9);
  EXPECT_NEAR(v[0].start_time, 0.201, 1e-12);
  EXPECT_NEAR(v[0].end_time, 0.4, 1e-12);
  const std::vector<std::string> lines = limitWarnings(v, limits);
  ASSERT_EQ(lines.size(), 1U);
  EXPECT_NE(lines[0].find("gripper 0 of step 1 (point 8) at t = 0."), std::string::npos) << lines[0];
  EXPECT_NE(lines[0].find("speed 0.5 m/s exceeds limits.max_speed 0.4"), std::string::npos) << lines[0];

  limits.max_speed = 0.6;
  EXPECT_TRUE(checkLimits(c.integrator, c.rope.rod, c.rope.initial, schedule, theta, limits, {}).empty());
}

TEST(ExportLimits, WorkspaceAngularSpeedAndGripperDistance) {
  const Case c;
  // The rope spans x ∈ [−0.09, 0.09]; step 0 pulls both ends together and turns them.
  const ControlSchedule schedule({GraspStep{{0, 8}}}, 0.5, 1, kDt);
  Eigen::VectorXd theta = Eigen::VectorXd::Zero(schedule.parameterCount());
  theta(schedule.offset(0, 0, 0, 0)) = 0.1;
  theta(schedule.offset(0, 1, 0, 0)) = -0.1;
  theta(schedule.offset(0, 0, 2, 0)) = 2.0;
  RobotLimits limits;
  limits.workspace = boxPolygon(Eigen::Vector2d(-0.075, -1.0), Eigen::Vector2d(1.0, 1.0));
  limits.max_angular_speed = 1.0;
  limits.min_gripper_distance = 0.1;
  const std::vector<LimitViolation> v =
      checkLimits(c.integrator, c.rope.rod, c.rope.initial, schedule, theta, limits, {});
  ASSERT_EQ(v.size(), 3U);
  EXPECT_EQ(v[0].kind, LimitKind::kWorkspace);
  EXPECT_EQ(v[0].gripper, 0);
  EXPECT_EQ(v[0].time, 0.0);  // the grasp frame starts at x = −0.09 + 0.01: 5 mm outside
  EXPECT_NEAR(v[0].value, 0.005, 1e-9);
  EXPECT_EQ(v[1].kind, LimitKind::kAngularSpeed);
  EXPECT_NEAR(v[1].value, 2.0, 1e-6);
  EXPECT_EQ(v[2].kind, LimitKind::kMinGripperDistance);
  EXPECT_EQ(v[2].other_point, 8);
  // 0.16 m apart, closing at 0.2 m/s: below 0.1 m after 0.3 s, 0.06 m at the release.
  EXPECT_NEAR(v[2].start_time, 0.301, 2e-3);
  EXPECT_NEAR(v[2].time, 0.5, 1e-12);
  EXPECT_NEAR(v[2].value, 0.06, 1e-6);
  const std::vector<std::string> lines = limitWarnings(v, limits);
  ASSERT_EQ(lines.size(), 3U);
  EXPECT_NE(lines[0].find("outside limits.workspace"), std::string::npos) << lines[0];
  EXPECT_NE(lines[1].find("angular speed 2 rad/s exceeds limits.max_angular_speed 1"), std::string::npos)
      << lines[1];
  EXPECT_NE(lines[2].find("grippers 0 and 1 of step 0 (points 0 and 8)"), std::string::npos) << lines[2];
  EXPECT_NE(lines[2].find("limits.min_gripper_distance 0.1"), std::string::npos) << lines[2];
}

TEST(ExportLimits, AtMostAFewLinesPerKindThenACount) {
  const Case c;
  GraspSequence sequence;
  for (int k = 0; k < 6; ++k) sequence.push_back(GraspStep{{k % 2 == 0 ? 0 : 8}});
  const ControlSchedule schedule(sequence, 0.05, 1, kDt);
  const Eigen::VectorXd theta = constantTwist(schedule, 0.5, 0.0, 0.0);
  RobotLimits limits;
  limits.max_speed = 0.1;
  const std::vector<LimitViolation> v =
      checkLimits(c.integrator, c.rope.rod, c.rope.initial, schedule, theta, limits, {});
  EXPECT_EQ(v.size(), 6U);
  const std::vector<std::string> lines = limitWarnings(v, limits, 3);
  ASSERT_EQ(lines.size(), 4U);
  EXPECT_NE(lines[0].find("of step 0"), std::string::npos) << lines[0];
  EXPECT_NE(lines[3].find("and 3 more speed violations"), std::string::npos) << lines[3];
}

}  // namespace
}  // namespace dloplan
