# Nebulon's demo universe: the eight nebulae of the thesis's chapter 6
# ("Visualisierung von planetarischen Nebeln in Celestia", Univ. Stuttgart 2012).
# Positions are J2000; distances and radii in light-years. The Mesh volumes are not
# shipped: Nebulon generates each from the preset named by its file stem into the user's
# cache folder on first use (`nebulon vol gen --preset NAME` makes one by hand). The four
# with a photograph in assets/images/ (Calabash, Red Rectangle, NGC 6826, NGC 7009) are
# reconstructed from it instead (`nebulon vol reconstruct`), and oriented on the sky from
# the photograph's footprint (assets/images/CREDITS.md): box +z towards the Sun, box +y the
# photograph's up (celestial north, turned by the footprint's rotation), Radius half the
# photograph's field at the catalog distance, CentralStar where the catalog position falls
# in the field.
# `Intensity` is a Nebulon extension (Celestia ignores unknown keys): the emission
# intensity each nebula starts with.

# Calabash Nebula: a protoplanetary nebula, a long, lopsided bipolar outflow of gas knots.
Nebula "Calabash Nebula:OH 231.8+04.2:Rotten Egg Nebula"
{
	Type      "Protoplanetary"
	Mesh      "calabash.vol"
	Intensity 1          # Nebulon extension: times the intensity that reproduces the photograph
	RA        7.7047
	Dec       -14.7139
	Distance  5000
	Radius    0.8495     # half the photograph's 70.1" field at 5000 ly (was 0.7)
	Axis      [-0.82227 0.56711 -0.04756]   # box +z to the Sun, +y north (field turned -0.20 deg)
	Angle     45.672
	CentralStar [-0.100 0.246 0]           # Nebulon extension: the catalog position in the field
	InfoURL   "https://en.wikipedia.org/wiki/Calabash_Nebula"
}

# Red Rectangle: a protoplanetary nebula, an X-shaped bicone with ladder-like rungs.
Nebula "Red Rectangle:HD 44179"
{
	Type      "Protoplanetary"
	Mesh      "red-rectangle.vol"
	Intensity 1          # Nebulon extension: times the intensity that reproduces the photograph
	RA        6.3328
	Dec       -10.6375
	Distance  2300
	Radius    0.1612     # half the photograph's 28.9" field at 2300 ly (was 0.35)
	Axis      [-0.98927 0.14440 -0.02234]   # box +z to the Sun, +y north (field turned -0.21 deg)
	Angle     34.434
	CentralStar [0.171 -0.024 0]           # Nebulon extension: the catalog position in the field
	InfoURL   "https://en.wikipedia.org/wiki/Red_Rectangle_Nebula"
}

# M2-9: a planetary nebula with twin narrow wings from a bright core (thesis Listing 5.1).
Nebula "M2-9:Minkowski 2-9"
{
	Type      "Planetary"
	Mesh      "m2-9.vol"
	Intensity 5          # Nebulon extension: starting intensity (Shift / Ctrl tune it)
	RA        17.0938
	Dec       -10.1423
	Distance  2100
	Radius    0.7
	Axis      [-0.1045 0.7799 0.6171]
	Angle     173.587
	InfoURL   "https://en.wikipedia.org/wiki/Minkowski_2-9"
}

# Mz 3, the Ant Nebula: a planetary nebula with two pairs of bulbous lobes and thin rays.
Nebula "Mz 3:Menzel 3:Ant Nebula"
{
	Type      "Planetary"
	Mesh      "mz3.vol"
	Intensity 4          # Nebulon extension: starting intensity (Shift / Ctrl tune it)
	RA        16.2871
	Dec       -51.9861
	Distance  8000
	Radius    1.0
	InfoURL   "https://en.wikipedia.org/wiki/Ant_Nebula"
}

# NGC 6302, the Bug Nebula: a broad butterfly planetary nebula with a dark dusty waist.
Nebula "NGC 6302:Bug Nebula"
{
	Type      "Planetary"
	Mesh      "ngc6302.vol"
	Intensity 3          # Nebulon extension: starting intensity (Shift / Ctrl tune it)
	RA        17.2289
	Dec       -37.1044
	Distance  3100
	Radius    1.6
	InfoURL   "https://en.wikipedia.org/wiki/NGC_6302"
}

# Cat's Eye Nebula: nested concentric shells around crossed inner ellipsoids.
Nebula "Cat's Eye Nebula:NGC 6543"
{
	Type      "Planetary"
	Mesh      "cats-eye.vol"
	Intensity 4          # Nebulon extension: starting intensity (Shift / Ctrl tune it)
	RA        17.9759
	Dec       66.6331
	Distance  3300
	Radius    0.2
	InfoURL   "https://en.wikipedia.org/wiki/Cat%27s_Eye_Nebula"
}

# NGC 6826, the Blinking Planetary: a bright inner shell with two red knots, a faint halo.
Nebula "NGC 6826:Blinking Planetary"
{
	Type      "Planetary"
	Mesh      "ngc6826.vol"
	Intensity 1          # Nebulon extension: times the intensity that reproduces the photograph
	RA        19.7467
	Dec       50.5250
	Distance  2000
	Radius    0.1616     # half the photograph's 33.3" field at 2000 ly (was 0.2)
	Axis      [-0.16000 -0.76439 0.62459]   # box +z to the Sun, +y north turned by 31.45 deg
	Angle     173.888
	CentralStar [-0.008 -0.088 0]          # Nebulon extension: the catalog position in the field
	InfoURL   "https://en.wikipedia.org/wiki/NGC_6826"
}

# NGC 7009, the Saturn Nebula: an ellipsoidal shell with ansae on thin jets.
Nebula "NGC 7009:Saturn Nebula"
{
	Type      "Planetary"
	Mesh      "ngc7009.vol"
	Intensity 1          # Nebulon extension: times the intensity that reproduces the photograph
	RA        21.0697
	Dec       -11.3633
	Distance  3000
	Radius    1.0576     # half the photograph's 145.4" field at 3000 ly (was 0.4)
	Axis      [-0.12612 -0.98651 0.10437]   # box +z to the Sun, +y north (field turned 0.01 deg)
	Angle     136.175
	CentralStar [0.000 0.010 0]            # Nebulon extension: the catalog position in the field
	InfoURL   "https://en.wikipedia.org/wiki/Saturn_Nebula"
}
