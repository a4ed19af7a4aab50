"""Where each quantity sits in the arrays the Ares-I simulation passes around: the one place that knows.

Every array of the plant, the flight software and the frame loop is a flat float array; this module
names its parts. A range is a ``slice`` and a single element an ``int``, both module-level constants,
which numba freezes into the compiled code (so ``x[X_Q_BI]`` costs what ``x[6:10]`` does) and plain
Python indexes with unchanged. The ``*_FIELDS`` tables list the named parts of each array in order;
the tests check that they tile the array.

Plant state x (``N_STATE`` floats), ECI positions and velocities, body rates, bending and TVC actuator:

    ======  ======================  ===================================================
    index   name                    meaning
    ======  ======================  ===================================================
    0:3     r_eci_ft                position of the cg, ECI (eq. 1)
    3:6     v_eci_ft_s              inertial velocity, ECI (eq. 2)
    6:10    q_bi                    attitude quaternion of the body w.r.t. ECI, scalar last
    10:13   omega_b_rad_s           body rates (p, q, r)
    13:19   eta                     bending-mode coordinates (eq. 50), inches
    19:25   eta_dot                 their rates
    25      delta_y_achieved_rad    achieved pitch gimbal angle
    26      delta_y_rate_rad_s      its rate
    27      delta_z_achieved_rad    achieved yaw gimbal angle
    28      delta_z_rate_rad_s      its rate
    ======  ======================  ===================================================

The names of the published parts are the field names of the vehicle/state message.

Plant input u (``N_INPUT``): pitch and yaw gimbal commands (rad) as they reach the actuator, RCS roll
torque command (ft-lbf). Outputs y (``N_OUT``, order of ``OUTPUT_NAMES``): the flight condition
published with the state. Controller output (``N_CMD_OUT``): the plant input, the error quaternion
and the held flag. IU measurement (``N_IMU``): measured attitude and rates at the instrument unit, and rates at the aft
skirt. Controller state: the pitch integral, two states per bending-filter section (pitch cascade, then
yaw), the last command, then the pitch and yaw bending-slope estimates of the blended controller.
"""
from numba import njit

# ------------------------------------------------------------------------------------- plant state
X_R_ECI_FT = slice(0, 3)
X_V_ECI_FT_S = slice(3, 6)
X_Q_BI = slice(6, 10)
X_OMEGA_B_RAD_S = slice(10, 13)
X_ETA = slice(13, 19)
X_ETA_DOT = slice(19, 25)
X_DELTA_Y_RAD = 25
X_DELTA_Y_RATE_RAD_S = 26
X_DELTA_Z_RAD = 27
X_DELTA_Z_RATE_RAD_S = 28
N_STATE = 29

STATE_FIELDS = (
    ("r_eci_ft", X_R_ECI_FT), ("v_eci_ft_s", X_V_ECI_FT_S), ("q_bi", X_Q_BI),
    ("omega_b_rad_s", X_OMEGA_B_RAD_S), ("eta", X_ETA), ("eta_dot", X_ETA_DOT),
    ("delta_y_achieved_rad", X_DELTA_Y_RAD), ("delta_y_rate_rad_s", X_DELTA_Y_RATE_RAD_S),
    ("delta_z_achieved_rad", X_DELTA_Z_RAD), ("delta_z_rate_rad_s", X_DELTA_Z_RATE_RAD_S),
)

# single components where the models work on scalars
X_P_RAD_S, X_Q_RAD_S, X_R_RAD_S = 10, 11, 12
# the rigid body (r, v, q, omega) and the two actuators (angle, rate): the rigid model's states
X_RIGID = slice(0, 13)
X_ACTUATORS = slice(25, 29)

# ------------------------------------------------------------------------------------- plant input
U_DELTA_Y_RAD = 0
U_DELTA_Z_RAD = 1
U_T_RCS_FTLBF = 2
U_GIMBALS = slice(0, 2)
N_INPUT = 3

# (angle, rate, commanding input) of the pitch actuator, then of the yaw one
ACTUATORS = ((X_DELTA_Y_RAD, X_DELTA_Y_RATE_RAD_S, U_DELTA_Y_RAD), (X_DELTA_Z_RAD, X_DELTA_Z_RATE_RAD_S, U_DELTA_Z_RAD))

# ------------------------------------------------------------------------------------- plant outputs
OUTPUT_NAMES = (
    "altitude_ft", "v_rel_ft_s", "mach", "qbar_psf", "alpha_rad", "beta_rad", "thrust_lbf", "x_cp_ft",
    "wind_b_x_ft_s", "wind_b_y_ft_s", "wind_b_z_ft_s", "euler_phi_deg", "euler_theta_deg", "euler_psi_deg",
    "mass_slug", "cg_x_ft", "cg_y_ft", "cg_z_ft", "latitude_deg", "longitude_deg", "base_force_lbf",
    "ixx_slugft2", "iyy_slugft2", "izz_slugft2", "ixy_slugft2", "ixz_slugft2", "iyz_slugft2",
    "vm_b_x_ft_s", "vm_b_y_ft_s", "vm_b_z_ft_s", "weight_lbf",
)
N_OUT = len(OUTPUT_NAMES)
(Y_ALTITUDE_FT, Y_V_REL_FT_S, Y_MACH, Y_QBAR_PSF, Y_ALPHA_RAD, Y_BETA_RAD, Y_THRUST_LBF, Y_X_CP_FT,
 Y_WIND_B_X_FT_S, Y_WIND_B_Y_FT_S, Y_WIND_B_Z_FT_S, Y_EULER_PHI_DEG, Y_EULER_THETA_DEG, Y_EULER_PSI_DEG,
 Y_MASS_SLUG, Y_CG_X_FT, Y_CG_Y_FT, Y_CG_Z_FT, Y_LATITUDE_DEG, Y_LONGITUDE_DEG, Y_BASE_FORCE_LBF,
 Y_IXX_SLUGFT2, Y_IYY_SLUGFT2, Y_IZZ_SLUGFT2, Y_IXY_SLUGFT2, Y_IXZ_SLUGFT2, Y_IYZ_SLUGFT2,
 Y_VM_B_X_FT_S, Y_VM_B_Y_FT_S, Y_VM_B_Z_FT_S, Y_WEIGHT_LBF) = range(N_OUT)
# the vectors among the outputs, named as the vehicle/state message's fields
Y_WIND_B_FT_S = slice(Y_WIND_B_X_FT_S, Y_WIND_B_Z_FT_S + 1)
Y_EULER_DEG = slice(Y_EULER_PHI_DEG, Y_EULER_PSI_DEG + 1)
Y_CG_FT = slice(Y_CG_X_FT, Y_CG_Z_FT + 1)
Y_INERTIA_SLUGFT2 = slice(Y_IXX_SLUGFT2, Y_IYZ_SLUGFT2 + 1)
Y_VM_B_FT_S = slice(Y_VM_B_X_FT_S, Y_VM_B_Z_FT_S + 1)

# ------------------------------------------------------------------------------------- IU measurement
IMU_Q_MEAS_BI = slice(0, 4)
IMU_OMEGA_MEAS_B_RAD_S = slice(4, 7)
IMU_OMEGA_AFT_MEAS_B_RAD_S = slice(7, 10)  # the aft-skirt rate gyros (the blended controller's second station)
N_IMU = 10
N_IMU_IU = 7  # the instrument unit's measurements, ahead of the aft-skirt gyros'
IMU_FIELDS = (("q_meas_bi", IMU_Q_MEAS_BI), ("omega_meas_b_rad_s", IMU_OMEGA_MEAS_B_RAD_S),
              ("omega_aft_meas_b_rad_s", IMU_OMEGA_AFT_MEAS_B_RAD_S))

# ------------------------------------------------------------------------------------- linear models
# the analytic models' coordinates (eq. 62-99): body velocity, body rates, attitude, then the bending
AN_UVW_B_FT_S = slice(0, 3)
AN_OMEGA_B_RAD_S = slice(3, 6)
AN_Q_BI = slice(6, 10)
AN_RIGID = slice(0, 10)
AN_ETA = slice(10, 16)
AN_ETA_DOT = slice(16, 22)
N_AN_RIGID = 10
N_AN_FLEX = 22
AN_FIELDS = (("uvw_b_ft_s", AN_UVW_B_FT_S), ("omega_b_rad_s", AN_OMEGA_B_RAD_S), ("q_bi", AN_Q_BI),
             ("eta", AN_ETA), ("eta_dot", AN_ETA_DOT))
# what the controller feeds back, as the linear models see it: 2 q_e (vector part) and the IU rates
MEAS_2QE = slice(0, 3)
MEAS_OMEGA_B_RAD_S = slice(3, 6)
N_MEAS = 6
# the loop analysis' measurement: the above and the aft-skirt rates, which only a blended controller reads
MEAS_OMEGA_AFT_B_RAD_S = slice(6, 9)
N_LOOP_MEAS = 9

# ------------------------------------------------------------------------------------- controller output
CMD_DELTA_Y_RAD = 0
CMD_DELTA_Z_RAD = 1
CMD_T_RCS_FTLBF = 2
CMD_U = slice(0, 3)       # the plant input, in the plant's input order
CMD_Q_ERR = slice(3, 7)   # error quaternion, scalar last: its vector part is half the attitude error
CMD_Q_ERR_PITCH = 4       # q_err's pitch component (2 q2e: the pitch loop's attitude error)
CMD_Q_ERR_YAW = 5
CMD_HELD = 7
N_CMD_OUT = 8

# ------------------------------------------------------------------------------------- controller state
CS_INTEGRAL = 0          # pitch integral of 2 q2e (rad s)
CS_FILTERS = 1           # first bending-filter state: 2 per section, the pitch cascade's, then the yaw one's
N_CS_LAST_CMD = N_INPUT  # the last command, held when an input is not finite
N_CS_BLEND = 4           # after the last command: the blended controller's bending-slope estimates (pitch, yaw,
#                          rad) and the filtered rate differences of the frame before (pitch, yaw, rad/s)


@njit(cache=True)
def controller_state_bounds(n_sections_pitch, n_sections_yaw, n_sections_blend):
    """(first yaw-filter state, first state of the last command, size) of the controller state. After
    the last command: the N_CS_BLEND slope-estimate states, then two states per section of the
    rate-difference filter, pitch then yaw."""
    yaw0 = CS_FILTERS + 2 * n_sections_pitch
    last0 = yaw0 + 2 * n_sections_yaw
    return yaw0, last0, last0 + N_CS_LAST_CMD + N_CS_BLEND + 4 * n_sections_blend


# ------------------------------------------------------------------------------------- frame-loop carry
# what a flight cut into chunks carries from one chunk to the next, besides the controller state
CARRY_CMD_PREV = slice(0, 3)  # controller output of the frame before (plant input order)
CARRY_Q_CMD = slice(3, 7)     # guidance's attitude command
CARRY_U = slice(7, 10)        # the input the dynamics applied last
CARRY_PHASE = 10              # guidance phase id
N_CARRY = 11
CARRY_FIELDS = (("cmd_prev", CARRY_CMD_PREV), ("q_cmd", CARRY_Q_CMD), ("u", CARRY_U), ("phase", CARRY_PHASE))
