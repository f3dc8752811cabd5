%
(pocket_outline.nc: a lid's outline, counter-clockwise, and a slot, clockwise, as CAM writes them)
(units mm, absolute, XY plane; scaractl import --z 30 puts Z0 at z = 30 mm)
O1001
G21 G90 G17 G94
G0 Z20.
G0 X260. Y-40.
G1 Z0. F600.
G1 X320. Y-40. F1200.
G3 X340. Y-20. I0. J20.
G1 X340. Y20.
G3 X320. Y40. R20.
G1 X260. Y40.
G3 X250. Y30. I0. J-10.
G1 Y-30.
G3 X260. Y-40. R10.
G0 Z20.
G0 X280. Y0.
G91 (the slot, incremental)
G1 Z-20. F300.
G1 X30. F900.
G2 X0. Y-10. R5. (clockwise round the slot's ends)
G1 X-30.
G2 X0. Y10. R5.
G90
G4 P0.5
G0 Z20.
M30
%
