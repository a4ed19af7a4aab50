"""Where each quantity sits in the NESC check-case model's arrays: its state and its output row.

State x (``N_STATE`` floats), as the Ares-I plant's rigid-body part (``aresim.models.layout``) but its
own array:

    ======  ==============  ==============================================
    index   name            meaning
    ======  ==============  ==============================================
    0:3     r_eci_ft        position of the cg, ECI
    3:6     v_eci_ft_s      inertial velocity, ECI
    6:10    q_bi            attitude quaternion w.r.t. ECI, scalar last
    10:13   omega_b_rad_s   body rates w.r.t. inertial space (p, q, r)
    ======  ==============  ==============================================

An output row holds the columns of the NESC reference CSVs (``COLUMNS``, named and in their units,
CASES.md section 4); ``C_*`` name the columns and the vectors among them.
"""
X_R_ECI_FT = slice(0, 3)
X_V_ECI_FT_S = slice(3, 6)
X_Q_BI = slice(6, 10)
X_OMEGA_B_RAD_S = slice(10, 13)
N_STATE = 13
STATE_FIELDS = (("r_eci_ft", X_R_ECI_FT), ("v_eci_ft_s", X_V_ECI_FT_S), ("q_bi", X_Q_BI),
                ("omega_b_rad_s", X_OMEGA_B_RAD_S))

COLUMNS = (
    "time",
    "eiPosition_ft_X", "eiPosition_ft_Y", "eiPosition_ft_Z",
    "gePosition_ft_X", "gePosition_ft_Y", "gePosition_ft_Z",
    "eiVelocity_ft_s_X", "eiVelocity_ft_s_Y", "eiVelocity_ft_s_Z",
    "feVelocity_ft_s_X", "feVelocity_ft_s_Y", "feVelocity_ft_s_Z",
    "altitudeMsl_ft", "longitude_deg", "latitude_deg", "localGravity_ft_s2",
    "eulerAngle_deg_Yaw", "eulerAngle_deg_Pitch", "eulerAngle_deg_Roll",
    "bodyAngularRateWrtEi_deg_s_Roll", "bodyAngularRateWrtEi_deg_s_Pitch", "bodyAngularRateWrtEi_deg_s_Yaw",
    "altitudeRateWrtMsl_ft_min",
    "speedOfSound_ft_s", "airDensity_slug_ft3", "ambientPressure_lbf_ft2", "ambientTemperature_dgR",
    "aero_bodyForce_lbf_X", "aero_bodyForce_lbf_Y", "aero_bodyForce_lbf_Z",
    "aero_bodyMoment_ftlbf_L", "aero_bodyMoment_ftlbf_M", "aero_bodyMoment_ftlbf_N",
    "mach", "dynamicPressure_lbf_ft2", "trueAirspeed_nmi_h",
)
N_COL = len(COLUMNS)
COL = {name: i for i, name in enumerate(COLUMNS)}


def _vector(first):
    """The three columns from ``first`` on, as a slice."""
    return slice(COL[first], COL[first] + 3)


C_TIME = COL["time"]
C_EI_POSITION_FT = _vector("eiPosition_ft_X")
C_GE_POSITION_FT = _vector("gePosition_ft_X")
C_EI_VELOCITY_FT_S = _vector("eiVelocity_ft_s_X")
C_FE_VELOCITY_FT_S = _vector("feVelocity_ft_s_X")
C_ALTITUDE_MSL_FT = COL["altitudeMsl_ft"]
C_LONGITUDE_DEG = COL["longitude_deg"]
C_LATITUDE_DEG = COL["latitude_deg"]
C_LOCAL_GRAVITY_FT_S2 = COL["localGravity_ft_s2"]
C_EULER_321_DEG = _vector("eulerAngle_deg_Yaw")            # yaw, pitch, roll
C_BODY_RATE_DEG_S = _vector("bodyAngularRateWrtEi_deg_s_Roll")
C_ALTITUDE_RATE_FT_MIN = COL["altitudeRateWrtMsl_ft_min"]
C_SPEED_OF_SOUND_FT_S = COL["speedOfSound_ft_s"]
C_AIR_DENSITY_SLUG_FT3 = COL["airDensity_slug_ft3"]
C_AMBIENT_PRESSURE_PSF = COL["ambientPressure_lbf_ft2"]
C_AMBIENT_TEMPERATURE_R = COL["ambientTemperature_dgR"]
C_AERO_FORCE_B_LBF = _vector("aero_bodyForce_lbf_X")
C_AERO_MOMENT_B_FTLBF = _vector("aero_bodyMoment_ftlbf_L")
C_MACH = COL["mach"]
C_QBAR_PSF = COL["dynamicPressure_lbf_ft2"]
C_TRUE_AIRSPEED_KT = COL["trueAirspeed_nmi_h"]
