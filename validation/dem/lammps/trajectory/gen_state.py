"""Random non-overlapping spheres (d = 1) at phi = 0.1 with Gaussian velocities (Theta = 6.3)
plus the streaming profile (y - L/2) e_x: state.txt for dem_trace and data.lmp for in.many.

usage: gen_state.py N SEED
"""
import random, math, sys
N=int(sys.argv[1]); phi=0.1; seed=int(sys.argv[2]); theta=6.3
random.seed(seed)
L=(N*math.pi/6/phi)**(1/3)
pts=[]
while len(pts)<N:
    p=[random.random()*L for _ in range(3)]
    ok=True
    for q in pts:
        d=[p[k]-q[k] for k in range(3)]
        d=[x-L*round(x/L) for x in d]
        if d[0]**2+d[1]**2+d[2]**2<1.05**2: ok=False;break
    if ok: pts.append(p)
vs=[[random.gauss(0,math.sqrt(theta)) for _ in range(3)] for _ in range(N)]
m=[sum(v[k] for v in vs)/N for k in range(3)]
vs=[[v[k]-m[k] for k in range(3)] for v in vs]
for i in range(N): vs[i][0]+= (pts[i][1]-L/2)*1.0
with open('state.txt','w') as f:
    f.write("%d %.17g\n"%(N,L))
    for p,v in zip(pts,vs): f.write(" ".join("%.17g"%x for x in p+v)+"\n")
with open('data.lmp','w') as f:
    f.write("gen\n\n%d atoms\n1 atom types\n0 %.17g xlo xhi\n0 %.17g ylo yhi\n0 %.17g zlo zhi\n0 0 0 xy xz yz\n\nAtoms\n\n"%(N,L,L,L))
    for i,p in enumerate(pts): f.write("%d 1 1.0 %.17g %.17g %.17g %.17g\n"%(i+1,6/math.pi,*p))
    f.write("\nVelocities\n\n")
    for i,v in enumerate(vs): f.write("%d %.17g %.17g %.17g 0 0 0\n"%(i+1,*v))
