"""KCS principal particulars, prime-II scales and the MMG coefficients.

Every number the simulator uses lives here, once. Sources: the model sheet
``shared/reference/kcs_mmg.md`` (KCS particulars; Yoshimura and Masumoto 2012 hull
derivatives; SIMMAN KCS propeller/rudder interaction factors; Deraj et al. 2023 wind model and
rudder actuator). The masses below reproduce Table 2 of the seed paper.

Prime-II normalisation: lengths by L, speeds by U_des, time by L / U_des, forces by
0.5 rho L d U_des^2, moments by 0.5 rho L^2 d U_des^2. Names ending in ``_ND`` are
non-dimensional in that system.
"""

import math

from kcs_common.units import FROUDE, G_MPS2, L_M, TIME_SCALE_S, U_DES_MPS  # noqa: F401

# --- Principal particulars (full scale) ---------------------------------------------------
B_M = 32.2                       #: breadth [m]
DRAFT_M = 10.8                   #: design draft d [m]
CB = 0.651                       #: block coefficient [-]
XG_M = -3.404                    #: LCG from midship, forward positive [m]
KZZ_L = 0.25                     #: yaw radius of gyration / L [-]
RHO_WATER_KGPM3 = 1025.0         #: sea-water density [kg/m^3]
RHO_AIR_KGPM3 = 1.225            #: air density [kg/m^3]
DISPLACEMENT_M3 = CB * L_M * B_M * DRAFT_M   #: displacement volume [m^3]

# --- Prime-II scales ------------------------------------------------------------------------

_HALF_L2_D = 0.5 * L_M ** 2 * DRAFT_M         # mass scale / rho  [m^3]
_HALF_L4_D = 0.5 * L_M ** 4 * DRAFT_M         # inertia scale / rho [m^5]

# --- Masses (paper Table 2) -----------------------------------------------------------------
M_ND = DISPLACEMENT_M3 / _HALF_L2_D           #: m'    = 0.18228
XG_ND = XG_M / L_M                            #: x_G'  = -0.0148
MX_ND = 1790.85 / _HALF_L2_D                  #: m_x'  = 0.006269 (surge added mass)
MY_ND = 44324.18 / _HALF_L2_D                 #: m_y'  = 0.155164 (sway added mass)
JZZ_ND = 140067300.0 / _HALF_L4_D             #: J_zz' = 0.009268 (yaw added moment)
IZZ_ND = M_ND * (KZZ_L ** 2 + XG_ND ** 2)     #: I_zz' = 0.011432

# --- Hull derivatives (Yoshimura and Masumoto 2012), drift angle beta in rad ---------------
X0 = -0.0167
XBB = -0.0549
XBR_MINUS_MY = -0.1084
XRR = -0.0120
XBBBB = -0.0417

YB = 0.2252
YR_MINUS_MX = 0.0398
YBBB = 1.7179
YBBR = -0.4832
YBRR = 0.8341
YRRR = -0.0050

NB = 0.1111
NR = -0.0465
NBBB = 0.1752
NBBR = -0.6168
NBRR = 0.0512
NRRR = -0.0387

# --- Propeller (fixed pitch, constant revolutions at the self-propulsion point) -------------
PROP_RPM = 115.5
PROP_REV_S = PROP_RPM / 60.0                  #: n [rev/s]
PROP_D_M = 7.9                                #: D_P [m]
WAKE_P = 0.355                                #: w_P
THRUST_DEDUCTION = 0.207                      #: t_P
KT_A0 = 0.5228                                #: K_T = A0 + A1 J + A2 J^2
KT_A1 = -0.4390
KT_A2 = -0.0609

# --- Rudder -----------------------------------------------------------------------------------
RUDDER_AREA_RATIO = 1.0 / 54.86               #: A_R / (L d)
RUDDER_ASPECT = 2.164                         #: Lambda
F_ALPHA = 6.13 * RUDDER_ASPECT / (2.25 + RUDDER_ASPECT)   #: rudder lift gradient f_alpha
EPSILON_R = 0.956
ETA_R = 0.7979                                #: D_P / rudder height
KAPPA_R = 0.633
XP_ND = -0.4565                               #: x_P' propeller position
LR_ND = -0.755                                #: l_R'
GAMMA_R_POS = 0.492                           #: gamma_R when beta_P > 0
GAMMA_R_NEG = 0.338                           #: gamma_R when beta_P <= 0
T_R = 0.258
A_H = 0.361
XH_ND = -0.436
XR_ND = -0.5

# --- Rudder actuator (paper section 2, after Deraj et al. 2023) -----------------------------
RUDDER_LIMIT_RAD = math.radians(35.0)         #: command saturation [rad]
RUDDER_RATE_MAX_RAD_S = math.radians(5.0)     #: rate cap [rad/s]
RUDDER_RATE_MAX_ND = RUDDER_RATE_MAX_RAD_S * TIME_SCALE_S  #: rate cap [rad per L/U_des]
RUDDER_TIME_CONSTANT_ND = 0.1                 #: first-order T_R [L/U_des] (about 1.9 s)

# --- Wind (paper section 5.3 after Deraj et al. 2023; 1:75.5 model-scale areas) -------------
WIND_MODEL_L_M = 3.0464
WIND_MODEL_B_M = 0.4265
WIND_MODEL_DEPTH_M = 0.2517
WIND_MODEL_DRAFT_M = 0.1430
WIND_AX_M2 = WIND_MODEL_B_M * (WIND_MODEL_DEPTH_M - WIND_MODEL_DRAFT_M)   #: frontal area
WIND_AY_M2 = WIND_MODEL_L_M * (WIND_MODEL_DEPTH_M - WIND_MODEL_DRAFT_M)   #: lateral area
#: q' / U_rw'^2 = rho_air / (rho_water L_m d_m)  [1/m^2]
WIND_Q_PER_U2 = RHO_AIR_KGPM3 / (RHO_WATER_KGPM3 * WIND_MODEL_L_M * WIND_MODEL_DRAFT_M)

# --- Wind, Blendermann (1994) "container ship, loaded" (as tabulated in Fossen's MSS) --------
BLENDERMANN_CD_T = 0.90                       #: transverse drag coefficient CD_t
BLENDERMANN_CD_LAF_BOW = 0.55                 #: CD_lAF(0), head winds (|gamma_r| <= 90 deg)
BLENDERMANN_CD_LAF_STERN = 0.55               #: CD_lAF(pi), stern winds
BLENDERMANN_DELTA = 0.40                      #: cross-force parameter delta
BLENDERMANN_KAPPA = 1.4                       #: rolling-moment factor (3 DOF: unused)

# --- KCS above-water geometry, loaded (an ESTIMATE: the KCS has no published windage drawing;
# the reasoning and the sum are in docs/sea.md). Depth 19.0 m, draught 10.8 m: freeboard 8.2 m.
KCS_LOA_M = 243.0                             #: length over all [m] (SIMMAN 2008 KCS)
KCS_DEPTH_M = 19.0                            #: moulded depth D [m]
KCS_FREEBOARD_M = KCS_DEPTH_M - DRAFT_M       #: 8.2 m
KCS_TIER_M = 2.59                             #: one container tier, 8 ft 6 in [m]
KCS_DECK_TIERS = 5                            #: deck load, tiers
KCS_DECK_STACK_LENGTH_M = 180.0               #: length of the deck stacks [m]
KCS_DECK_STACK_ROWS_WIDTH_M = 12 * 2.44 + 2.0  #: 12 rows of 8 ft boxes plus lashing gaps [m]
KCS_DECK_STACK_CENTRE_M = 5.0                 #: stacks' centre, forward of midships [m]
KCS_HOUSE_EXPOSED_L_M2 = 230.0                #: deckhouse + funnel above the stacks, side [m^2]
KCS_HOUSE_EXPOSED_F_M2 = 200.0                #: deckhouse above the stacks, front [m^2]
KCS_HOUSE_X_M = -90.0                         #: deckhouse (aft) from midships [m]
KCS_HOUSE_Z_M = KCS_FREEBOARD_M + KCS_DECK_TIERS * KCS_TIER_M + 6.0   #: its centroid height
_HULL_L_M2 = KCS_LOA_M * KCS_FREEBOARD_M
_STACK_H_M = KCS_DECK_TIERS * KCS_TIER_M
_STACK_L_M2 = KCS_DECK_STACK_LENGTH_M * _STACK_H_M
KCS_WIND_AL_M2 = _HULL_L_M2 + _STACK_L_M2 + KCS_HOUSE_EXPOSED_L_M2    #: lateral area A_L
KCS_WIND_AF_M2 = (B_M * KCS_FREEBOARD_M + KCS_DECK_STACK_ROWS_WIDTH_M * _STACK_H_M
                  + KCS_HOUSE_EXPOSED_F_M2)                           #: frontal area A_F
#: s_L, centroid of A_L from midships, forward positive [m]
KCS_WIND_SL_M = (_STACK_L_M2 * KCS_DECK_STACK_CENTRE_M
                 + KCS_HOUSE_EXPOSED_L_M2 * KCS_HOUSE_X_M) / KCS_WIND_AL_M2
#: s_H, centroid of A_L above the waterline [m] (roll only; documented, unused in 3 DOF)
KCS_WIND_SH_M = (_HULL_L_M2 * 0.5 * KCS_FREEBOARD_M
                 + _STACK_L_M2 * (KCS_FREEBOARD_M + 0.5 * _STACK_H_M)
                 + KCS_HOUSE_EXPOSED_L_M2 * KCS_HOUSE_Z_M) / KCS_WIND_AL_M2

# --- Ocean current and speed setting -----------------------------------------------------------
PROP_REV_S_DESIGN = PROP_REV_S                #: propeller revolutions at the design speed [rev/s]
