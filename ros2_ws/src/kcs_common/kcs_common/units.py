"""The prime-II scales that every message conversion needs: ship length, design speed, time.

Lengths are divided by L, speeds by U_des, time by L / U_des (paper Sec. 2). The ship's other
particulars and the MMG coefficients are in :mod:`kcs_sim.constants`, which takes these from
here so that each number lives once.
"""
import math

L_M = 230.0                      #: KCS length between perpendiculars L [m]
G_MPS2 = 9.80665                 #: gravity [m/s^2]
FROUDE = 0.26                    #: design Froude number [-]
U_DES_MPS = FROUDE * math.sqrt(G_MPS2 * L_M)  #: design speed U_des (about 12.35 m/s, 24 kn)
TIME_SCALE_S = L_M / U_DES_MPS                #: L / U_des (about 18.62 s)
