"""The plant's arrays: which index of the state, the scalar parameters, the per-joint tables (geometry,
hydraulics, flow, limits), the auxiliary outputs and the kernels' scratch rows holds what (SI units)."""

# state layout
ALPHA, ALPHA_D, BETA, BETA_D, EXT, EXT_D, SLEW, SLEW_D = range(8)
PRESSURE = 8          # 8 + 2j: chamber A, 9 + 2j: chamber B
SPOOL = 16            # 16 + j
SPOOL_D = 20          # 20 + j
E_PUMP, E_ACTUATORS = 24, 25
PAY_X, PAY_Y, PAY_VX, PAY_VY = 26, 27, 28, 29   # payload on a rope (in the crane's plane, m and m/s)
E_LOAD_SENSING = 30   # ∫ p_pump · (flow drawn) dt: what a load-sensing variable pump would deliver (J)
N_STATE = 31

# scalar parameters
(L1, M1, M2, M_EXT, LOAD, J_SLEW, K_SHOULDER, EI_EXT, ZETA_S, K_STOP, BULK, VISC, Q_PUMP, RELIEF, MARGIN,
 P_TANK, DP_COMP, DP_MO, WN, ZETA_V, RATE, OC_PILOT, OC_CRACK, OC_SPAN, OC_DP, GRAV, C1, C2, SUPPLY_P, ROPE_L,
 ROPE_K, ROPE_C, M_PAYLOAD, CUSHION_L, CUSHION_MIN) = range(35)
N_SCALARS = 35

# auxiliary outputs
(AUX_THETA_C_SHOULDER, AUX_THETA_C_ELBOW, AUX_TORQUE_SHOULDER, AUX_TORQUE_ELBOW, AUX_PUMP_PRESSURE,
 AUX_PUMP_DELIVERED, AUX_FLOW0, AUX_FLOW1, AUX_FLOW2, AUX_FLOW3) = range(10)
N_AUX = 10

# per-actuator tables, one row per joint (slew, shoulder, elbow, extension); flags are 1.0 (yes) or 0.0
# geometry `geo`: how the cylinder's length follows its joint angle
KIND_PIVOT, KIND_ROTARY, KIND_LINEAR, KIND_QUADRANGLE = 0, 1, 2, 3
GEO_KIND = 0          # KIND_*
GEO_PIVOT_A = 1       # pivot: the cylinder's mounting points' distances from the joint (m)
GEO_PIVOT_B = 2
GEO_OFFSET = 3        # pivot: the inside angle is sign · joint angle + offset (rad)
GEO_SIGN = 4
GEO_GEAR = 5          # rotary: the drive's gear (m/rad)
GEO_QUADRANGLE = 6    # quadrangle: 6..15, β3..β7 (rad) then l3..l7 (m), in quadrangle_length's order
N_QUADRANGLE = 10
N_GEO = GEO_QUADRANGLE + N_QUADRANGLE
# hydraulics `hyd`
HYD_PISTON_AREA = 0   # chamber A (m²)
HYD_ANNULUS_AREA = 1  # chamber B, the rod side (m²)
HYD_REGENERATIVE = 2  # flag: extending returns the rod side's oil to chamber A
HYD_DEAD_VOLUME_A = 3  # chamber A's volume with the piston at its end (m³)
HYD_DEAD_VOLUME_B = 4
HYD_LENGTH_MIN = 5    # cylinder length at the joint's end stops (m)
HYD_LENGTH_MAX = 6
HYD_COULOMB = 7       # Coulomb friction (N)
HYD_OVERCENTRE = 8    # flag: an over-centre valve holds the load side
HYD_LOCKED = 9        # flag: the joint keeps its start position
HYD_OC_GAIN = 10      # a holding valve's orifice gain fully open (m³/s/√Pa)
HYD_BURST_A = 11      # a burst hose at port A: its orifice gain (m³/s/√Pa); 0 while the hose is whole
HYD_BURST_B = 12
N_HYD = 13
# flow `flow`: the valve section
FLOW_DEADBAND_EXT = 0   # spool travel (fraction) without flow, extending
FLOW_DEADBAND_RET = 1   # the same retracting
FLOW_CURVE_EXT = 2      # 2..5: c0..c3 (m³/s) of the flow over the travel past the dead-band, extending
FLOW_CURVE_RET = 6      # 6..9: the same retracting
N_CURVE = 4
FLOW_RATED = 10         # rated flow (m³/s), which sizes the meter-out, holding-valve and regeneration orifices
FLOW_ORIFICE_VALVE = 11  # flag: an uncompensated 4/3 orifice valve instead of a compensated section
FLOW_ORIFICE_GAIN = 12  # that valve's orifice gain at full stroke (m³/s/√Pa)
N_FLOW = 13
# limits `lim`: the joint's end stops (rad; m for the extension)
LIM_MIN, LIM_MAX = 0, 1
N_LIM = 2

# scratch rows of `work` (N_WORK × 4, a column per joint); `advance` keeps it from step to step
WORK_Q_NOM = 0        # a compensated section's nominal flow, unsigned (m³/s)
WORK_P_IN = 1         # the pressure of the port it feeds (Pa)
WORK_QA = 2           # flow into chamber A (m³/s)
WORK_QB = 3           # flow out of chamber B (m³/s)
WORK_ACTIVE = 4       # flag: the section draws flow
WORK_LENGTH = 5       # the cylinder's length at the last step (m; 0 before the first)
WORK_K_OUT_A = 6      # the spool's meter-out gain from port A to tank (m³/s/√Pa; 0 while it does not connect them)
WORK_K_OUT_B = 7
N_WORK = 8
