/*
 * ftsmc_controller.c - firmware adapter of the FTDO-FTSMC cascade (out-of-tree controller).
 *
 * @GENERATED_BY@
 *
 * Reads the setpoint and the state estimate in firmware units and conventions (degrees,
 * legacy inverted pitch in state->attitude.pitch, deg/s gyro, quaternion x-y-z-w), runs the
 * position loop at FTSMC_POS_RATE and the attitude loop at FTSMC_ATT_RATE (decimated from the
 * 1 kHz stabilizer tick) and outputs a total thrust [N] and body torques [N m]
 * (controlModeForceTorque).
 *
 * Setpoint handling (log variable ctrlFtsmcLog.mode):
 *   0  x, y, z absolute (position / full-state / high-level commander): the full cascade;
 *   1  z absolute, x or y not (e.g. the supervisor's level-out after a setpoint timeout): the
 *      horizontal reference is replaced by the measured position with zero velocity and
 *      acceleration (hold altitude, damp horizontal motion, tilt bounded by maxTilt);
 *   2  no absolute z and thrust > 0 (attitude / velocity setpoints, not supported): level
 *      attitude (or the setpoint's absolute roll/pitch) with the setpoint's thrust mapped
 *      linearly onto 0..maxThrust;
 *   3  stop setpoint (no absolute z, thrust 0): motors off and controller reset.
 * ctrlFtsmcLog.fallback is 1 whenever mode != 0 or a loop used its numeric fallback.
 */
#include <math.h>
#include <stdbool.h>
#include <stdint.h>

#include "FreeRTOS.h"
#include "task.h"

#define DEBUG_MODULE "FTSMC"
#include "debug.h"

#include "app.h"
#include "controller.h"
#include "log.h"
#include "param.h"

#include "ftsmc_core.h"
#include "ftsmc_params.h"

#define DEG2RAD 0.0174532925199433f

/* gains: the parameter group points straight into this struct, so a write takes effect at the
 * next loop run */
static ftsmcGains_t gains = FTSMC_DEFAULT_GAINS;
static float ratePosHz = FTSMC_DEFAULT_RATE_POS_HZ;
static float rateAttHz = FTSMC_DEFAULT_RATE_ATT_HZ;

static ftsmcCascade_t cascade;
static float yawHold;      /* yaw target while the setpoint gives none [rad] */
static uint8_t yawHoldSet;
static uint8_t spMode;     /* see the file comment */
static uint8_t fallback;   /* 1: not flying the full cascade */
static float logThrust;    /* last output [N] */
static float logTorque[3]; /* last output [N m] */

/* loop rate [Hz] from a rate parameter; rates that do not divide the 1 kHz tick use the default */
static uint32_t loopRate(float rateHz, uint32_t defaultRate)
{
  const uint32_t r = (rateHz > 0.0f && rateHz <= (float)RATE_MAIN_LOOP) ? (uint32_t)(rateHz + 0.5f) : 0u;
  if (r == 0u || (RATE_MAIN_LOOP % r) != 0u) {
    return defaultRate;
  }
  return r;
}

static void resetController(void)
{
  ftsmcCascadeReset(&cascade);
  yawHoldSet = 0u;
}

void controllerOutOfTreeInit(void)
{
  resetController();
  spMode = 3u;
  fallback = 1u;
}

bool controllerOutOfTreeTest(void)
{
  return true;
}

static float quatYaw(const quaternion_t *q)
{
  return atan2f(2.0f * (q->w * q->z + q->x * q->y), 1.0f - 2.0f * (q->y * q->y + q->z * q->z));
}

static void setOutput(control_t *control, float thrustN, const float torque[3])
{
  control->controlMode = controlModeForceTorque;
  control->thrustSi = thrustN;
  control->torqueX = torque[0];
  control->torqueY = torque[1];
  control->torqueZ = torque[2];
  logThrust = thrustN;
  logTorque[0] = torque[0];
  logTorque[1] = torque[1];
  logTorque[2] = torque[2];
}

void controllerOutOfTree(control_t *control, const setpoint_t *setpoint, const sensorData_t *sensors,
                         const state_t *state, const stabilizerStep_t stabilizerStep)
{
  const bool zAbs = setpoint->mode.z == modeAbs;
  const bool xyAbs = setpoint->mode.x == modeAbs && setpoint->mode.y == modeAbs;

  if (!zAbs && !(setpoint->thrust > 0.0f)) {
    /* stop / idle setpoint: motors off, start afresh with the next setpoint */
    const float zero[3] = {0.0f, 0.0f, 0.0f};
    resetController();
    spMode = 3u;
    fallback = 1u;
    setOutput(control, 0.0f, zero);
    return;
  }

  /* measurement: SI, right-handed (the estimate's pitch is stored inverted) */
  ftsmcMeasurement_t meas = {
    {state->position.x, state->position.y, state->position.z},
    {state->velocity.x, state->velocity.y, state->velocity.z},
    {state->attitude.roll * DEG2RAD, -state->attitude.pitch * DEG2RAD, state->attitude.yaw * DEG2RAD},
    {sensors->gyro.x * DEG2RAD, sensors->gyro.y * DEG2RAD, sensors->gyro.z * DEG2RAD},
  };
  if (!yawHoldSet) {
    yawHold = meas.euler[2];
    yawHoldSet = 1u;
  }

  /* reference: yaw from the setpoint's quaternion (full state), its absolute yaw, or held */
  float yaw = yawHold;
  if (setpoint->mode.quat == modeAbs) {
    yaw = quatYaw(&setpoint->attitudeQuaternion);
  } else if (setpoint->mode.yaw == modeAbs) {
    yaw = setpoint->attitude.yaw * DEG2RAD;
  }
  yawHold = yaw;
  ftsmcReference_t ref = {
    {setpoint->position.x, setpoint->position.y, setpoint->position.z},
    {setpoint->velocity.x, setpoint->velocity.y, setpoint->velocity.z},
    {setpoint->acceleration.x, setpoint->acceleration.y, setpoint->acceleration.z},
    yaw, setpoint->attitudeRate.yaw * DEG2RAD, 0.0f,
  };

  /* FTSMC_POS_RATE = POSITION_RATE and FTSMC_ATT_RATE = ATTITUDE_RATE unless the params say otherwise */
  const uint32_t posRate = loopRate(ratePosHz, FTSMC_POS_RATE);
  const uint32_t attRate = loopRate(rateAttHz, FTSMC_ATT_RATE);
  const bool runPos = RATE_DO_EXECUTE(posRate, stabilizerStep);
  const bool runAtt = RATE_DO_EXECUTE(attRate, stabilizerStep);
  const float posDt = 1.0f / (float)posRate;
  const float attDt = 1.0f / (float)attRate;
  float thrust;
  float torque[3];

  if (zAbs) {
    const uint8_t mode = xyAbs ? 0u : 1u;
    if (mode != spMode) {
      resetController();
      yawHold = yaw;
      yawHoldSet = 1u;
    }
    spMode = mode;
    if (!xyAbs) {
      ref.p[0] = meas.p[0];
      ref.p[1] = meas.p[1];
      ref.v[0] = 0.0f;
      ref.v[1] = 0.0f;
      ref.a[0] = 0.0f;
      ref.a[1] = 0.0f;
    }
    ftsmcCascadeStep(&gains, &cascade, &ref, &meas, runPos, runAtt, posDt, attDt, &thrust, torque);
  } else {
    /* attitude-style setpoint: level (or its absolute roll/pitch), its thrust, yaw held */
    if (spMode != 2u) {
      resetController();
      yawHold = yaw;
      yawHoldSet = 1u;
    }
    spMode = 2u;
    if (runAtt || !cascade.haveAtt || cascade.attOut.fallback) {
      const ftsmcAttitudeReference_t aref = {
        setpoint->mode.roll == modeAbs ? setpoint->attitude.roll * DEG2RAD : 0.0f,
        setpoint->mode.pitch == modeAbs ? -setpoint->attitude.pitch * DEG2RAD : 0.0f,
        yaw, 0.0f, 0.0f,
      };
      ftsmcAttitudeStep(&gains, &cascade.att, &aref, &meas, attDt, &cascade.attOut);
      cascade.haveAtt = 1u;
    }
    float t = setpoint->thrust / 65535.0f * gains.limits.maxThrustN;
    thrust = t < gains.limits.maxThrustN ? t : gains.limits.maxThrustN;
    torque[0] = cascade.attOut.torque[0];
    torque[1] = cascade.attOut.torque[1];
    torque[2] = cascade.attOut.torque[2];
  }
  fallback = (spMode != 0u || cascade.posOut.fallback || cascade.attOut.fallback) ? 1u : 0u;
  setOutput(control, thrust, torque);
}

void appMain(void)
{
  DEBUG_PRINT("FTDO-FTSMC out-of-tree controller (select with stabilizer.controller = 6)\n");
  while (1) {
    vTaskDelay(M2T(2000));
  }
}

/* ---------------------------------------------------------------- parameters and log */

@PARAM_TABLE@

@LOG_TABLE@
