#include "sprr/dynamics/quadrotor.h"

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunnonlinsol/sunnonlinsol_fixedpoint.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace sprr::dynamics {
namespace {

constexpr int kStateSize = 17;
using Vector17d = Eigen::Matrix<double, kStateSize, 1>;

// What CVODE integrates: the first 13 components; the rotor speeds (the last 4) are solved
// in closed form.
constexpr int kIntegrated = 13;
constexpr int kP = 0;
constexpr int kV = 3;
constexpr int kQ = 6;  // w, x, y, z
constexpr int kOmega = 10;
constexpr int kRotor = 13;
constexpr double kInvSqrt2 = 0.70710678118654752440;
constexpr double kMinQuaternionNorm = 1e-6;
// Rotor i's drag-torque sign (see quadrotor.h): 0 and 2 clockwise, 1 and 3 counter-clockwise.
constexpr double kYawSign[4] = {1.0, -1.0, 1.0, -1.0};
// sin/cos of theta_i = 45 deg + i 90 deg, times 1/sqrt(2) already folded in.
constexpr double kRotorCos[4] = {kInvSqrt2, -kInvSqrt2, -kInvSqrt2, kInvSqrt2};
constexpr double kRotorSin[4] = {kInvSqrt2, kInvSqrt2, -kInvSqrt2, -kInvSqrt2};

bool AllFinite(const QuadrotorState& s) {
  return s.p_world.allFinite() && s.v_world.allFinite() && s.q_world_body.coeffs().allFinite() &&
         s.omega_body_radps.allFinite() && s.rotor_speed_radps.allFinite();
}

}  // namespace

void QuadrotorDerivative(const QuadrotorParams& params, const Vector17d& x,
                         const Eigen::Vector4d& rotor_cmd_radps, Vector17d* x_dot) {
  const Eigen::Quaterniond q(x[kQ], x[kQ + 1], x[kQ + 2], x[kQ + 3]);
  const Eigen::Vector3d v = x.segment<3>(kV);
  const Eigen::Vector3d omega = x.segment<3>(kOmega);
  const Eigen::Vector4d w = x.segment<4>(kRotor);

  double thrust_N = 0.0;
  Eigen::Vector3d moment_body = Eigen::Vector3d::Zero();
  const double arm_m = params.arm_length_m;
  for (int i = 0; i < 4; ++i) {
    const double f_i = params.thrust_coeff_N_per_radps2 * w[i] * w[i];
    thrust_N += f_i;
    // r_i x (0, 0, f_i) = (L sin theta_i f_i, -L cos theta_i f_i, 0)
    moment_body.x() += arm_m * kRotorSin[i] * f_i;
    moment_body.y() -= arm_m * kRotorCos[i] * f_i;
    moment_body.z() += kYawSign[i] * params.moment_ratio_m * f_i;
  }

  // q is not exactly unit inside a step; the rotation uses its normalised form.
  const Eigen::Vector3d body_z_world = q.normalized() * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d accel =
      (thrust_N * body_z_world - params.linear_drag_Ns_per_m * v) / params.mass_kg -
      params.gravity_mps2 * Eigen::Vector3d::UnitZ();

  // dq/dt = 1/2 q (x) (0, omega)
  const double qw = x[kQ], qx = x[kQ + 1], qy = x[kQ + 2], qz = x[kQ + 3];
  const double wx = omega.x(), wy = omega.y(), wz = omega.z();
  const Eigen::Vector4d q_dot(
      0.5 * (-qx * wx - qy * wy - qz * wz), 0.5 * (qw * wx + qy * wz - qz * wy),
      0.5 * (qw * wy + qz * wx - qx * wz), 0.5 * (qw * wz + qx * wy - qy * wx));

  const Eigen::Vector3d inertia = params.Inertia();
  const Eigen::Vector3d j_omega = inertia.cwiseProduct(omega);
  const Eigen::Vector3d omega_dot = (moment_body - omega.cross(j_omega)).cwiseQuotient(inertia);

  const Eigen::Vector4d w_cmd =
      rotor_cmd_radps.cwiseMax(params.rotor_speed_min_radps).cwiseMin(params.rotor_speed_max_radps);

  x_dot->segment<3>(kP) = v;
  x_dot->segment<3>(kV) = accel;
  x_dot->segment<4>(kQ) = q_dot;
  x_dot->segment<3>(kOmega) = omega_dot;
  x_dot->segment<4>(kRotor) = (w_cmd - w) / params.motor_time_constant_s;
}

struct Quadrotor::Cvode {
  SUNContext context = nullptr;
  N_Vector y = nullptr;
  N_Vector abs_tol = nullptr;
  SUNNonlinearSolver solver = nullptr;
  void* mem = nullptr;

  ~Cvode() {
    if (mem != nullptr) CVodeFree(&mem);
    if (solver != nullptr) SUNNonlinSolFree(solver);
    if (abs_tol != nullptr) N_VDestroy(abs_tol);
    if (y != nullptr) N_VDestroy(y);
    if (context != nullptr) SUNContext_Free(&context);
  }

  // CVODE integrates p, v, q and omega; the rotor speeds enter at their exact value at t
  // (RotorSpeedsAt), so the fast motor lag never limits CVODE's step.
  static int Rhs(double t, N_Vector y, N_Vector y_dot, void* user_data) {
    const auto* self = static_cast<const Quadrotor*>(user_data);
    Vector17d x;
    x.head<kIntegrated>() =
        Eigen::Map<const Eigen::Matrix<double, kIntegrated, 1>>(N_VGetArrayPointer(y));
    if (!x.head<kIntegrated>().allFinite()) return 1;  // recoverable: CVODE retries smaller
    x.segment<4>(kRotor) = self->RotorSpeedsAt(t);
    Vector17d x_dot;
    QuadrotorDerivative(self->params_, x, self->cmd_radps_, &x_dot);
    Eigen::Map<Eigen::Matrix<double, kIntegrated, 1>>(N_VGetArrayPointer(y_dot)) =
        x_dot.head<kIntegrated>();
    return 0;
  }

  // CVODE reports errors here instead of on stderr; the last message is kept for the caller.
  static void ErrorHandler(int error_code, const char* module, const char* function, char* msg,
                           void* user_data) {
    auto* self = static_cast<Quadrotor*>(user_data);
    self->stats_.last_cvode_flag = error_code;
    self->stats_.last_error = std::string(module ? module : "CVODE") +
                              "::" + (function ? function : "?") + ": " + (msg ? msg : "");
  }
};

namespace {

void CheckFlag(int flag, const char* what) {
  if (flag < 0) throw std::runtime_error(std::string("Quadrotor: CVODE setup failed in ") + what);
}

void PackState(const QuadrotorState& s, double* y) {
  Eigen::Map<Eigen::Vector3d>(y + kP) = s.p_world;
  Eigen::Map<Eigen::Vector3d>(y + kV) = s.v_world;
  y[kQ] = s.q_world_body.w();
  y[kQ + 1] = s.q_world_body.x();
  y[kQ + 2] = s.q_world_body.y();
  y[kQ + 3] = s.q_world_body.z();
  Eigen::Map<Eigen::Vector3d>(y + kOmega) = s.omega_body_radps;
}

void UnpackState(const double* y, QuadrotorState* s) {
  s->p_world = Eigen::Map<const Eigen::Vector3d>(y + kP);
  s->v_world = Eigen::Map<const Eigen::Vector3d>(y + kV);
  s->q_world_body = Eigen::Quaterniond(y[kQ], y[kQ + 1], y[kQ + 2], y[kQ + 3]);
  s->omega_body_radps = Eigen::Map<const Eigen::Vector3d>(y + kOmega);
}

}  // namespace

Quadrotor::Quadrotor(const QuadrotorParams& params, const IntegratorOptions& options)
    : params_(params), options_(options), cvode_(std::make_unique<Cvode>()) {
  params_.Validate();
  if (!(options_.rel_tol > 0.0) || !(options_.max_step_s >= 0.0) ||
      !(options_.initial_step_tick_fraction >= 0.0 && options_.initial_step_tick_fraction <= 1.0) ||
      options_.max_num_steps <= 0) {
    throw std::runtime_error(
        "Quadrotor: IntegratorOptions need rel_tol > 0, max_step_s >= 0, "
        "initial_step_tick_fraction in [0, 1], max_num_steps > 0");
  }
  Cvode& c = *cvode_;
  CheckFlag(SUNContext_Create(nullptr, &c.context), "SUNContext_Create");
  c.y = N_VNew_Serial(kIntegrated, c.context);
  c.abs_tol = N_VNew_Serial(kIntegrated, c.context);
  if (c.y == nullptr || c.abs_tol == nullptr) CheckFlag(-1, "N_VNew_Serial");
  double* tol = N_VGetArrayPointer(c.abs_tol);
  std::fill(tol + kP, tol + kV, options_.abs_tol_position_m);
  std::fill(tol + kV, tol + kQ, options_.abs_tol_velocity_mps);
  std::fill(tol + kQ, tol + kOmega, options_.abs_tol_quaternion);
  std::fill(tol + kOmega, tol + kRotor, options_.abs_tol_body_rate_radps);
  for (int i = 0; i < kIntegrated; ++i) {
    if (!(tol[i] > 0.0)) throw std::runtime_error("Quadrotor: absolute tolerances must be > 0");
  }

  state_.rotor_speed_radps.setConstant(params_.rotor_speed_min_radps);
  cmd_radps_ = state_.rotor_speed_radps;
  PackState(state_, N_VGetArrayPointer(c.y));

  c.mem = CVodeCreate(CV_ADAMS, c.context);
  if (c.mem == nullptr) CheckFlag(-1, "CVodeCreate");
  CheckFlag(CVodeSetErrHandlerFn(c.mem, &Cvode::ErrorHandler, this), "CVodeSetErrHandlerFn");
  CheckFlag(CVodeInit(c.mem, &Cvode::Rhs, 0.0, c.y), "CVodeInit");
  CheckFlag(CVodeSVtolerances(c.mem, options_.rel_tol, c.abs_tol), "CVodeSVtolerances");
  CheckFlag(CVodeSetUserData(c.mem, this), "CVodeSetUserData");
  c.solver = SUNNonlinSol_FixedPoint(c.y, 0, c.context);
  if (c.solver == nullptr) CheckFlag(-1, "SUNNonlinSol_FixedPoint");
  CheckFlag(CVodeSetNonlinearSolver(c.mem, c.solver), "CVodeSetNonlinearSolver");
  CheckFlag(CVodeSetMaxNumSteps(c.mem, options_.max_num_steps), "CVodeSetMaxNumSteps");
  if (options_.max_step_s > 0.0) {
    CheckFlag(CVodeSetMaxStep(c.mem, options_.max_step_s), "CVodeSetMaxStep");
  }
}

Quadrotor::~Quadrotor() = default;

Status Quadrotor::Reset(const QuadrotorState& state, double t_s) {
  if (!AllFinite(state) || !std::isfinite(t_s) || state.q_world_body.norm() < kMinQuaternionNorm) {
    return Status::kInvalidArgument;
  }
  state_ = state;
  state_.q_world_body.normalize();
  state_.rotor_speed_radps = state_.rotor_speed_radps.cwiseMax(params_.rotor_speed_min_radps)
                                 .cwiseMin(params_.rotor_speed_max_radps);
  t_s_ = t_s;
  warm_ = false;
  return Status::kOk;
}

Eigen::Vector4d Quadrotor::RotorSpeedsAt(double t_s) const {
  // dw/dt = (w_cmd - w) / tau with w_cmd constant over the tick.
  const double decay = std::exp(-(t_s - tick_start_s_) / params_.motor_time_constant_s);
  return cmd_radps_ + (tick_start_rotor_radps_ - cmd_radps_) * decay;
}

Status Quadrotor::Step(const Eigen::Vector4d& rotor_cmd_radps, double dt_s) {
  if (!(dt_s > 0.0) || !std::isfinite(dt_s)) return Status::kInvalidArgument;
  for (int i = 0; i < 4; ++i) {
    const double u =
        std::isfinite(rotor_cmd_radps[i]) ? rotor_cmd_radps[i] : params_.rotor_speed_min_radps;
    cmd_radps_[i] = std::clamp(u, params_.rotor_speed_min_radps, params_.rotor_speed_max_radps);
  }
  Cvode& c = *cvode_;
  double* y = N_VGetArrayPointer(c.y);
  tick_start_s_ = t_s_;
  tick_start_rotor_radps_ = state_.rotor_speed_radps;
  const double t_end = t_s_ + dt_s;
  double t_reached = t_s_;
  int flag = 0;
  if (!warm_) {
    PackState(state_, y);
    flag = CVodeReInit(c.mem, t_s_, c.y);
    cvode_steps_ = 0;
    cvode_rhs_evals_ = 0;
    if (flag >= 0 && options_.initial_step_tick_fraction > 0.0) {
      flag = CVodeSetInitStep(c.mem, options_.initial_step_tick_fraction * dt_s);
    }
  }
  if (flag >= 0) flag = CVodeSetStopTime(c.mem, t_end);
  if (flag >= 0) flag = CVode(c.mem, t_end, c.y, &t_reached, CV_NORMAL);
  long steps = 0;
  long rhs_evals = 0;
  CVodeGetNumSteps(c.mem, &steps);
  CVodeGetNumRhsEvals(c.mem, &rhs_evals);
  stats_.steps += steps - cvode_steps_;
  stats_.rhs_evals += rhs_evals - cvode_rhs_evals_;
  cvode_steps_ = steps;
  cvode_rhs_evals_ = rhs_evals;
  ++stats_.ticks;
  warm_ = false;
  if (flag < 0) {
    stats_.last_cvode_flag = flag;
    ++stats_.failures;
    return Status::kIntegratorFailure;
  }
  const Eigen::Map<const Eigen::Matrix<double, kIntegrated, 1>> x(y);
  if (!x.allFinite()) {
    ++stats_.failures;
    return Status::kIntegratorFailure;
  }
  UnpackState(y, &state_);
  state_.rotor_speed_radps = RotorSpeedsAt(t_end);
  const double norm = state_.q_world_body.norm();
  stats_.max_quaternion_norm_error =
      std::max(stats_.max_quaternion_norm_error, std::abs(norm - 1.0));
  state_.q_world_body.coeffs() /= norm;
  // Lag from inside [w_min, w_max] toward a saturated command stays inside; clamp away the
  // round-off of the exponential.
  state_.rotor_speed_radps = state_.rotor_speed_radps.cwiseMax(params_.rotor_speed_min_radps)
                                 .cwiseMin(params_.rotor_speed_max_radps);
  t_s_ = t_end;
  warm_ = true;
  return Status::kOk;
}

}  // namespace sprr::dynamics
