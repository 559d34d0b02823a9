# Nebulon's demo universe: the eight nebulae of the thesis's chapter 6
# ("Visualisierung von planetarischen Nebeln in Celestia", Univ. Stuttgart 2012).
# Positions are J2000; distances and radii in light-years. The Mesh volumes are not
# shipped: Nebulon generates each from the preset named by its file stem into the user's
# cache folder on first use (`nebulon vol gen --preset NAME` makes one by hand). The four
# with a photograph beside this file (Calabash, Red Rectangle, NGC 6826, NGC 7009; credits
# in CREDITS.md) name it as their Mesh and are reconstructed from it on first use, like any
# add-on's photograph. Their placement is what `nebulon addon photo` writes for them from
# the photograph's footprint (the command above each entry): box +z towards the Sun, box +y
# the photograph's up, Radius half the photograph's field at the catalog distance, the
# position and CentralStar at the central star the reconstruction finds.
# `Intensity` is a Nebulon extension (Celestia ignores unknown keys): the emission
# intensity each nebula starts with.
# `AbsMag` is each nebula's integrated V magnitude m (the source beside it) at the catalog
# distance d: M = m − 5·log10(d / 32.6156 ly) (SPEC §1.3). Seen from afar, where no volume is
# loaded, a nebula is a point as bright as a star of that magnitude.

# Calabash Nebula: a protoplanetary nebula, a long, lopsided bipolar outflow of gas knots.
# Placed by: nebulon addon photo catalogs/calabash.png --name "Calabash Nebula:OH 231.8+04.2:Rotten Egg Nebula" --distance 5000 \
#   --ra 7.7046333 --dec -14.716300 --field 70.088 --rotation -0.2021 --type Protoplanetary --out DIR
Nebula "Calabash Nebula:OH 231.8+04.2:Rotten Egg Nebula"
{
	Type      "Protoplanetary"
	Mesh      "calabash.png"
	Intensity 1          # Nebulon extension: times the intensity that reproduces the photograph
	RA        7.70463330
	Dec       -14.7163000
	Distance  5000
	AbsMag    -1.46     # V 9.47 (SIMBAD, OH 231.84+04.22 / QX Pup) at 5000 ly
	Radius    0.8494905   # half the photograph's 70.088" field at 5000 ly
	Axis      [-0.82229243 0.56707514 -0.04754939]   # box +z to the Sun, +y the photograph's up
	Angle     45.673474
	CentralStar [0.00000 0.00000 0.00000]   # Nebulon extension: the central star in the box
	InfoURL   "https://en.wikipedia.org/wiki/Calabash_Nebula"
}

# Red Rectangle: a protoplanetary nebula, an X-shaped bicone with ladder-like rungs.
# Placed by: nebulon addon photo catalogs/red-rectangle.png --name "Red Rectangle:HD 44179" --distance 2300 \
#   --ra 6.3328467 --dec -10.637400 --field 28.907 --rotation -0.2108 --type Protoplanetary --out DIR
Nebula "Red Rectangle:HD 44179"
{
	Type      "Protoplanetary"
	Mesh      "red-rectangle.png"
	Intensity 1          # Nebulon extension: times the intensity that reproduces the photograph
	RA        6.33284776
	Dec       -10.6373843
	Distance  2300
	AbsMag    -0.44     # V 8.8 (SIMBAD, HD 44179 = V777 Mon; the nebula is mostly its light) at 2300 ly
	Radius    0.1611669   # half the photograph's 28.907" field at 2300 ly
	Axis      [-0.98926484 0.14441574 -0.02234190]   # box +z to the Sun, +y the photograph's up
	Angle     34.433849
	CentralStar [-0.00391 0.00391 0.00000]   # Nebulon extension: the central star in the box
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
	AbsMag    5.66      # V 14.7 (SIMBAD, M 2-9) at 2100 ly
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
	AbsMag    1.85      # V 13.8 (SIMBAD, Mz 3) at 8000 ly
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
	AbsMag    -0.29     # visual 9.6 (Steinicke, Revised NGC/IC 2021) at 3100 ly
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
	AbsMag    -1.93     # visual 8.1 (Steinicke, Revised NGC/IC 2021) at 3300 ly
	Radius    0.2
	InfoURL   "https://en.wikipedia.org/wiki/Cat%27s_Eye_Nebula"
}

# NGC 6826, the Blinking Planetary: a bright inner shell with two red knots, a faint halo.
# Placed by: nebulon addon photo catalogs/ngc6826.png --name "NGC 6826:Blinking Planetary" --distance 2000 \
#   --ra 19.7467191 --dec 50.525366 --field 33.338 --rotation 31.4510 --out DIR
Nebula "NGC 6826:Blinking Planetary"
{
	Type      "Planetary"
	Mesh      "ngc6826.png"
	Intensity 1          # Nebulon extension: times the intensity that reproduces the photograph
	RA        19.74672538
	Dec       50.5251173
	Distance  2000
	AbsMag    -0.14     # visual 8.8 (Steinicke, Revised NGC/IC 2021) at 2000 ly
	Radius    0.1616272   # half the photograph's 33.338" field at 2000 ly
	Axis      [-0.16000531 -0.76438304 0.62459336]   # box +z to the Sun, +y the photograph's up
	Angle     173.888369
	CentralStar [-0.03906 -0.03906 0.00000]   # Nebulon extension: the central star in the box
	InfoURL   "https://en.wikipedia.org/wiki/NGC_6826"
}

# NGC 7009, the Saturn Nebula: an ellipsoidal shell with ansae on thin jets.
# Placed by: nebulon addon photo catalogs/ngc7009.png --name "NGC 7009:Saturn Nebula" --distance 3000 \
#   --ra 21.0697000 --dec -11.363500 --field 145.426 --rotation 0.0054 --out DIR
Nebula "NGC 7009:Saturn Nebula"
{
	Type      "Planetary"
	Mesh      "ngc7009.png"
	Intensity 1          # Nebulon extension: times the intensity that reproduces the photograph
	RA        21.06966244
	Dec       -11.3634210
	Distance  3000
	AbsMag    -1.82     # visual 8.0 (Burnham, Celestial Handbook 1978) at 3000 ly
	Radius    1.0575678   # half the photograph's 145.426" field at 3000 ly
	Axis      [-0.12611757 -0.98651009 0.10436571]   # box +z to the Sun, +y the photograph's up
	Angle     136.174687
	CentralStar [0.02734 0.00391 0.00000]   # Nebulon extension: the central star in the box
	InfoURL   "https://en.wikipedia.org/wiki/Saturn_Nebula"
}
