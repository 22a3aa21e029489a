// Command ln-render draws an OBJ mesh as fogleman/ln's hidden-line SVG, for
// bench/ln_compare.py: the same mesh and camera as `render --eye ...`.
//
//	ln-render -obj scene.obj -o out.svg -eye 3,2,1 -center 0,0,0 -up 0,0,1 \
//	    -fovy 40 -size 512 -step 0.01 [-paths triangles|features] [-crease 45]
//
// -paths triangles is ln's own Mesh.Paths (every triangle's three edges);
// -paths features gives ln the drawing's edge set instead (boundaries, creases
// sharper than -crease degrees and the silhouette seen from -eye), so that only
// the hidden-line method differs. Counts and seconds go to stderr as JSON.
package main

import (
	"encoding/json"
	"flag"
	"fmt"
	"math"
	"os"
	"strconv"
	"strings"
	"time"

	"github.com/fogleman/ln/ln"
)

func vector(s string) ln.Vector {
	f := strings.Split(s, ",")
	if len(f) != 3 {
		fail(fmt.Sprintf("expected x,y,z, got %q", s))
	}
	var v [3]float64
	for i, x := range f {
		n, err := strconv.ParseFloat(strings.TrimSpace(x), 64)
		if err != nil {
			fail(fmt.Sprintf("bad number %q", x))
		}
		v[i] = n
	}
	return ln.Vector{X: v[0], Y: v[1], Z: v[2]}
}

func fail(msg string) {
	fmt.Fprintln(os.Stderr, "ln-render: "+msg)
	os.Exit(2)
}

type edgeKey struct{ a, b ln.Vector }

func key(p, q ln.Vector) edgeKey {
	if p.X < q.X || (p.X == q.X && (p.Y < q.Y || (p.Y == q.Y && p.Z < q.Z))) {
		return edgeKey{p, q}
	}
	return edgeKey{q, p}
}

// featureMesh is ln's Mesh with the paths of the drawing's edges: boundaries,
// creases and the silhouette from the eye, each edge once.
type featureMesh struct {
	*ln.Mesh
	eye    ln.Vector
	crease float64
}

func (m *featureMesh) Paths() ln.Paths {
	faces := map[edgeKey][]*ln.Triangle{}
	var order []edgeKey
	for _, t := range m.Triangles {
		for _, e := range [3][2]ln.Vector{{t.V1, t.V2}, {t.V2, t.V3}, {t.V3, t.V1}} {
			k := key(e[0], e[1])
			if _, seen := faces[k]; !seen {
				order = append(order, k)
			}
			faces[k] = append(faces[k], t)
		}
	}
	normal := func(t *ln.Triangle) ln.Vector {
		return t.V2.Sub(t.V1).Cross(t.V3.Sub(t.V1)).Normalize()
	}
	cosCrease := math.Cos(m.crease * math.Pi / 180)
	var result ln.Paths
	for _, k := range order {
		ts := faces[k]
		draw := len(ts) != 2
		if !draw {
			n0, n1 := normal(ts[0]), normal(ts[1])
			f0 := n0.Dot(m.eye.Sub(ts[0].V1)) > 0
			f1 := n1.Dot(m.eye.Sub(ts[1].V1)) > 0
			draw = f0 != f1 || n0.Dot(n1) < cosCrease
		}
		if draw {
			result = append(result, ln.Path{k.a, k.b})
		}
	}
	return result
}

func main() {
	obj := flag.String("obj", "", "OBJ file to draw")
	out := flag.String("o", "", "SVG file to write")
	eye := flag.String("eye", "", "eye point x,y,z")
	center := flag.String("center", "0,0,0", "point looked at x,y,z")
	up := flag.String("up", "0,0,1", "up vector x,y,z")
	fovy := flag.Float64("fovy", 40, "vertical field of view, degrees")
	near := flag.Float64("near", 0.1, "near plane distance")
	far := flag.Float64("far", 100, "far plane distance")
	size := flag.Float64("size", 512, "image width and height, pixels")
	step := flag.Float64("step", 0.01, "length the paths are chopped into for visibility tests (world units)")
	paths := flag.String("paths", "triangles", "triangles (ln's Mesh.Paths) or features")
	crease := flag.Float64("crease", 45, "with -paths features: draw edges whose faces meet at more than this, degrees")
	flag.Parse()
	if *obj == "" || *out == "" || *eye == "" {
		fail("-obj, -o and -eye are required")
	}
	start := time.Now()
	mesh, err := ln.LoadOBJ(*obj)
	if err != nil {
		fail(err.Error())
	}
	loaded := time.Since(start).Seconds()
	e := vector(*eye)
	scene := ln.Scene{}
	switch *paths {
	case "triangles":
		scene.Add(mesh)
	case "features":
		scene.Add(&featureMesh{mesh, e, *crease})
	default:
		fail("-paths is triangles or features")
	}
	drawn := scene.Render(e, vector(*center), vector(*up), *size, *size, *fovy, *near, *far, *step)
	rendered := time.Since(start).Seconds()
	if err := drawn.WriteToSVG(*out, *size, *size); err != nil {
		fail(err.Error())
	}
	points := 0
	for _, p := range drawn {
		points += len(p)
	}
	stats, _ := json.Marshal(map[string]interface{}{
		"triangles": len(mesh.Triangles), "polylines": len(drawn), "points": points,
		"load_seconds": loaded, "render_seconds": rendered - loaded,
		"seconds": time.Since(start).Seconds(),
	})
	fmt.Fprintln(os.Stderr, string(stats))
}
