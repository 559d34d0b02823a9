# Nebulon's real reflection and dark nebulae (issue 28): dust lit by the catalog's own
# stars, and dark clouds. Nebulon's own file (GPL-2.0-or-later); sources in CREDITS.md and
# beside each number. Positions are J2000; distances and radii in light-years.
#
# The Mesh volumes are not shipped: Nebulon generates each from the `vol gen` preset named
# by its file stem into the user's cache folder on first use (`nebulon vol gen --preset
# NAME` makes one by hand). Each is a `.vol` version 2 with a dust channel whose optical
# depth along a reference ray is the cited one (src/volume/generate/dusty.rs).
#
# Every box is oriented as `nebulon addon photo` orients a photograph's: box +z from the
# nebula to the Sun, +y to celestial north on the sky, +x to the west (IC 2118: +x along its
# tail, away from Rigel). Radius is half the box's longest edge: the angular size named
# beside it at the catalog distance. The lighting stars are the shipped star catalogs'
# (stars.dat, Hipparcos 2; HD 38563 A and B and HD 200775's name in stars-nebulae.stc), and
# each nebula is placed at its stars' catalog distance, so that they light it.
#
# `Intensity` on a reflection nebula is an exposure, as a long photograph's is: at Intensity 1
# the scattered light is the physical one (the stars' catalog magnitudes through the
# photometric zero point of src/universe/lights.rs), and real reflection nebulae are then
# far too faint to see (about 20-22 mag/arcsec²). Each value below was chosen by eye from
# the `--goto` view, so that the lit dust around the stars shows as in photographs without
# saturating. It scales the volume's light only: the far point of a nebula with `AbsMag`
# keeps its magnitude, and one without gets its point from its volume's emission, which a
# reflection nebula has none of.
#
# Reflection nebulae carry no `AbsMag` but where an integrated magnitude was measured: their
# light is their stars' light, scattered (the renderer's part), and the dark clouds send
# none. No `Albedo` or `Anisotropy` is given: the defaults for interstellar dust in V apply
# (src/dust/constants.rs).

# NGC 1435, the Merope Nebula: the Pleiades' dust, a sheet of interstellar dust the cluster
# drifts through, lying just in front of the stars as seen from the Sun (Gibson & Nordsieck
# 2003, ApJ 589, 362; White & Bally 1993, ApJ 409, 234), lit by Merope, Alcyone, Electra,
# Maia and the rest. The box is centred among the cluster's bright stars at its VLBI
# distance (444.2 ly, Melis et al. 2014, Science 345, 1029; stars-nebulae.stc puts the
# members there): 1.36° across (a radius of 5.26 ly at 444.2 ly), the densest dust south
# of Merope; the sheet lies 0.9 to 2.4 ly in front of the stars.
Nebula "NGC 1435:Merope Nebula"
{
	Type      "Reflection"
	Mesh      "ngc1435.vol"
	Intensity 60        # exposure (file head): the nebulosity round Merope and Alcyone just saturates
	RA        3.7700000
	Dec       24.130000
	Distance  444.2
	Radius    5.26      # half of 1.36° at 444.2 ly
	Axis      [0.02005499 -0.91488374 0.40321897]   # box +z to the Sun, +y north
	Angle     33.456927
	InfoURL   "https://en.wikipedia.org/wiki/Merope_Nebula"
}

# NGC 7023, the Iris Nebula: HD 200775 (HIP 103763) in a biconical cavity of the molecular
# cloud L1174 (Fuente et al. 1998, A&A 339, 575), centred on the star at its Hipparcos 2
# distance (1726 ly; Gaia puts it nearer, at about 1170 ly, but the shipped star is here).
# The box spans the 18' field Fuente et al. mapped (4.5 ly at 1726 ly).
Nebula "NGC 7023:Iris Nebula"
{
	Type      "Reflection"
	Mesh      "ngc7023.vol"
	Intensity 30        # exposure (file head): more saturates the walls
	RA        21.0269200
	Dec       68.163300
	Distance  1725.6951
	Radius    4.5       # half of 18' at 1726 ly
	Axis      [0.15718498 -0.68848276 0.70801439]   # box +z to the Sun, +y north
	Angle     138.178455
	InfoURL   "https://en.wikipedia.org/wiki/Iris_Nebula"
}

# M 78 (NGC 2068): the brightest reflection nebula of Orion B, 8' x 6' (V 8.3), lit by HD
# 38563 A and B on the face of the molecular cloud L1630, at 1350 ly (415 pc; Orion B at
# about 400-420 pc, Zucker et al. 2019, ApJ 879, 125). The box (12.2' across) holds the
# nebula and its stars to the north.
Nebula "M 78:NGC 2068"
{
	Type      "Reflection"
	Mesh      "m78.vol"
	Intensity 150       # exposure (file head): the fan lit, the stars unsaturated
	RA        5.7793333
	Dec       0.050000
	Distance  1350
	AbsMag    0.21      # V 8.3 (Burnham, Celestial Handbook 1978) at 1350 ly
	Radius    2.4       # half of 12.2' at 1350 ly
	Axis      [-0.98999273 -0.13816396 0.02872467]   # box +z to the Sun, +y north
	Angle     23.619112
	InfoURL   "https://en.wikipedia.org/wiki/Messier_78"
}

# IC 2118, the Witch Head Nebula: a cometary cloud 160' x 60' (RA 5h 04.4m, Dec -7° 11.5'),
# 2.6° west of Rigel, its head towards Rigel and its tail streaming away (Kun et al. 2001,
# PASJ 53, 1063). Placed at Rigel's Hipparcos 2 distance (863 ly), so that Rigel lights it
# from about 40 ly as the issue and the photographs have it (Kun et al. find 210 pc for
# its clouds). Box +x points along the tail, away from Rigel.
Nebula "IC 2118:Witch Head Nebula"
{
	Type      "Reflection"
	Mesh      "ic2118.vol"
	Intensity 1000      # exposure (file head): the most it goes to (Rigel: 40 ly)
	RA        5.0733333
	Dec       -7.190000
	Distance  862.85
	Radius    22.0      # half of 160' at 863 ly (20.1 ly), with a margin for the fade
	Axis      [-0.79846772 -0.19174069 0.57068802]   # box +z to the Sun, +x away from Rigel
	Angle     41.099768
	InfoURL   "https://en.wikipedia.org/wiki/Witch_Head_Nebula"
}

# Barnard 68: a Bok globule, dust only: a Bonnor-Ebert sphere of radius 12,500 AU at 125 pc
# (407.7 ly), A_V about 30 through its centre (Alves, Lada & Lada 2001, Nature 409, 159;
# the distance after de Geus et al. 1989, A&A 216, 44). SIMBAD's place (LDN 57).
Nebula "Barnard 68:LDN 57"
{
	Type      "Dark"
	Mesh      "barnard68.vol"
	RA        17.3772800
	Dec       -23.826100
	Distance  407.7
	Radius    0.22      # the globule's 12,500 AU (0.198 ly) is 0.9 of the box's half-edge
	Axis      [-0.03273163 0.99945848 0.00337373]   # box +z to the Sun, +y north
	Angle     171.444101
	InfoURL   "https://en.wikipedia.org/wiki/Barnard_68"
}

# The Horsehead Nebula (Barnard 33), a dark pillar of the molecular cloud L1630 in front of
# the glowing face of IC 434, at 1350 ly (Orion B, Zucker et al. 2019, ApJ 879, 125). One
# volume holds both: the Horsehead's dust, the dark cloud east of the ionisation front, and
# IC 434's emission behind them (so "IC 434" names this box too). 16' across.
Nebula "Horsehead Nebula:Barnard 33:IC 434"
{
	Type      "Dark"
	Mesh      "horsehead.vol"
	Intensity 8          # Nebulon extension: starting intensity (Shift / Ctrl tune it)
	RA        5.6830533
	Dec       -2.458300
	Distance  1350
	Radius    3.1       # half of 16' at 1350 ly
	Axis      [-0.98326966 -0.17911120 0.03316557]   # box +z to the Sun, +y north
	Angle     26.323022
	InfoURL   "https://en.wikipedia.org/wiki/Horsehead_Nebula"
}
