#!/bin/sh
# Regenerate validation/jamming/ (seed 001): the sweeps (resumable: finished runs are
# reused from */runs/<hash>/run.json) and their analyses. CPU: see README.md.
set -e
cd "$(dirname "$0")/../.."
g=target/release/granflow
v=validation/jamming
s=cases/dem/sweeps
# §1 2D linear flow curves, φ_J and the exponents
nice -n 19 $g jamming flow $v/flow-2d.toml --out $v/flow-2d
$g jamming analyse $v/flow-2d --bootstrap 200
# §2 oscillatory shear: the first small map, then the (γ0 × φ) map
nice -n 19 $g jamming oscillate $v/oscillate-2d.toml --out $v/oscillate-2d
$g jamming analyse $v/oscillate-2d
nice -n 19 $g jamming oscillate $s/jamming-oscillate-2d-map.toml --out $v/oscillate-2d-map
$g jamming analyse $v/oscillate-2d-map --phi-j 0.8398 --bootstrap 100
# its γ0 = 0.316 table over ω = 0.1, 0.0316 (README §2b: the map's sweep with
# --set 'amplitude=[0.316]' --set 'omega=[0.1, 0.0316]', its moduli.csv kept here)
$g jamming analyse $v/oscillate-2d-map/large-amplitude --phi-j 0.8398 --bootstrap 200
# the trained map: 3 periods discarded, 3 packings per point
nice -n 19 $g jamming oscillate $s/jamming-oscillate-2d-trained.toml --out $v/oscillate-2d-trained
$g jamming analyse $v/oscillate-2d-trained --phi-j 0.8398 --bootstrap 200
# §3 μ = 2 hysteresis loops, four packings per φ
nice -n 19 $g jamming hysteresis $v/hysteresis-2d.toml --out $v/hysteresis-2d
$g jamming analyse $v/hysteresis-2d --bootstrap 200
# §4 3D spheres
nice -n 19 $g jamming flow $s/jamming-flow-3d.toml --out $v/flow-3d
$g jamming analyse $v/flow-3d --bootstrap 200
# §5 Hertzian disks
nice -n 19 $g jamming flow $s/jamming-flow-2d-hertz.toml --out $v/flow-2d-hertz
$g jamming analyse $v/flow-2d-hertz --bootstrap 200
# §6 slower rates and N = 1024 near φ_J
nice -n 19 $g jamming flow $s/jamming-flow-2d-slow.toml --out $v/flow-2d-slow
$g jamming analyse $v/flow-2d $v/flow-2d-slow --out $v/flow-2d-slow --bootstrap 200
nice -n 19 $g jamming flow $s/jamming-flow-2d-n1024.toml --out $v/flow-2d-n1024
$g jamming analyse $v/flow-2d-n1024 --bootstrap 200
