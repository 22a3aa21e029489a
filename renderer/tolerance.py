"""The tolerances of the geometric tests: one value per question, each with its reason.

Numba kernels cannot read a dataclass, so a kernel takes the values it needs as scalar
arguments and its Python wrapper passes ``TOL.<field>``; nothing else in the package writes
a tolerance as a literal. The units:

- NPC: the depth-sort's coordinates, x and y divided by a power of two into [-1, 1] and
  NPC z in [0, 1], so a distance is a fraction of the picture's extent.
- unit-scaled world: the BSP builder's coordinates, world positions divided by the power of
  two at or above their largest magnitude (the largest |coordinate| is in (1/2, 1]).
- normalised points: the scene moved and scaled uniformly into [-1, 1]^3
  (``geometry.normalised_points``).
- quanta: the integer units of the visible-fragment booleans, 2^-29 of half the picture.
- relative: a ratio to a size named with the field, dimensionless.

The values are those the pictures and the goldens were made with; changing one changes
pictures.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Tolerances:
    # ---- depth-sort (hsr/depthsort.py), NPC -------------------------------------------------

    #: Distance within which a vertex is on a plane and overlap of two xy projections is only
    #: touching (NPC). Polygons that share an edge or a vertex, or lie in one plane, are then
    #: ordered by the plane tests instead of split, which the book's 1.001 explosion only
    #: approximates. Far above the rounding of a plane's value at unit scale (~1e-16), far
    #: below a pixel (2e-3 in these units for a picture 1000 pixels across).
    npc_on_plane: float = 1e-9

    #: A unit plane normal whose z component is at most this is seen edge-on: the plane
    #: contains the direction of the eye (+z), and either of its sides separates (§10.3.3,
    #: case 1). A cosine, dimensionless: the rounding of a unit normal is ~1e-16.
    edge_on: float = 1e-12

    # ---- BSP tree (hsr/bsp.py), unit-scaled world -------------------------------------------

    #: Distance within which a vertex is on a node's plane, relative to the diagonal of the
    #: batch's bounding box: coplanar and edge-sharing polygons are stored at the node or
    #: sent to one side, not split into slivers.
    world_on_plane: float = 1e-9

    #: A bound on the rounding of a plane's value at a vertex, and at a box's centre plus its
    #: half extents, relative to the largest |coordinate| (unit-scaled world): far above the
    #: few 1e-16 of either, so that a box clear of the plane by more than the on-plane
    #: distance plus this gives the vertex test's answer.
    plane_rounding: float = 1e-12

    #: A polygon whose twice-area is at most this times the squared diagonal of the batch's
    #: box has no plane of its own (relative): it is left out of the tree.
    world_degenerate_area: float = 1e-14

    #: Side of a node's plane for the eye, relative to the size of the terms of plane . eye:
    #: within it rounding could put the eye on either side, so the traversal keeps the node's
    #: polygons for the culling stage to decide.
    eye_side: float = 1e-9

    # ---- scene faces (geometry.degenerate_faces, geometry.merge_coincident) -----------------

    #: A face whose twice-area is at most this on normalised points (relative to half the
    #: scene's extent squared) has zero area and is dropped when the scene is made: its
    #: Newell normal is rounding, and it would be drawn in no direction at all.
    degenerate_area: float = 4e-14

    #: Vertices whose world coordinates agree when rounded to this many decimals are one
    #: vertex for the closed-mesh test: glTF exporters split vertices per face and write the
    #: copies with the same digits, which rounding cannot tell apart.
    coincident_decimals: int = 9

    # ---- file polygons (load/polygons.py) ---------------------------------------------------

    #: A file polygon is planar when every vertex is within this of its Newell plane,
    #: relative to the polygon's largest box extent: the twist of quads written with a few
    #: significant digits is kept, a real fold is ear-clipped.
    planarity: float = 1e-5

    #: A corner turns right (the polygon is not convex) when the sine of its turning angle
    #: is below minus this, relative (cross product over the two edge lengths): collinear
    #: corners, whose sine is rounding, stay convex.
    convex_turn: float = 1e-9

    #: Radians by which the total turning of a convex polygon may miss 2 pi: rounding of the
    #: atan2 sum, far below the 2 pi more of a star polygon's second winding.
    winding: float = 1e-6

    #: Ear clipping: a corner with a twice-area at most this times the polygon's squared span
    #: in its plane is collinear (relative), neither an ear nor a reflex corner.
    ear_area: float = 1e-12

    # ---- visible fragments (hsr/fragments.py), quanta ---------------------------------------

    #: Rings and polygons thinner than this (twice the area over the perimeter), in quanta,
    #: are rounding artefacts of the integer booleans along collinear edges: dropped.
    sliver_width: float = 2.0

    #: ``CleanPolygons`` distance, in quanta: a vertex within it of its neighbours' line is
    #: removed (Clipper's default, about sqrt 2: one quantum of rounding in each axis).
    clean_distance: float = 1.415

    #: A vertex within this many quanta of an occluder's edge line is on the line when a
    #: polygon is cut into convex pieces (``convex_rest``): polygons that only touch, which
    #: the integer pair test already sees as apart, are not cut into slivers.
    fragment_on_line: float = 1.0

    #: More convex pieces than this in one polygon's rest (a polygon torn by many occluders,
    #: as in a soup of intersecting triangles): the integer booleans take it instead, whose
    #: rings stay few however many pieces the cuts would make.
    fragment_pieces: int = 16

    #: A rest of up to this many convex pieces is joined by a union of its pieces; beyond
    #: it, by the difference of the polygon and all its occluders (a union of thousands of
    #: pieces costs more than the difference).
    fragment_pieces_joined: int = 256

    # ---- outlines (outline.py), pixel footprints ----------------------------------------------

    #: Two faces that are not neighbours on the surface but are seen in neighbouring samples
    #: are one surface at the pixel scale when the point seen of each lies within this many
    #: pixel footprints (the width of a pixel at its depth, in world units) of the other
    #: face's plane; farther, a gap separates them and the nearer one's outline is drawn (an
    #: occluding contour). A smooth surface of radius R pixels leaves the plane of a face one
    #: pixel away on the picture by about 1 / (2 R cos^2 theta) footprints, theta the angle
    #: between its normal and the line of sight: below 2 except within a fraction of a pixel
    #: of its silhouette (for R above 10 pixels), while a surface seen through a window or
    #: past a contour lies many footprints away; the noise of a scanned surface's triangles
    #: (tens of degrees between neighbours) stays below it except at grazing angles.
    outline_depth_gap: float = 2.0

    # ---- edges of a drawing (hsr/edges.py), device pixels and NPC depth ---------------------

    #: A point of an edge within this many pixels of a polygon's edge line is on its boundary,
    #: which hides it as the inside does (where the plane is nearer): an edge seen along the
    #: cut between two pieces of one occluding face lies on both pieces' boundaries (to the
    #: rounding of the projection, ~1e-12 pixels); far below what a file keeps (a tenth of
    #: a pixel).
    edge_on_line: float = 1e-6

    #: A polygon hides a point of an edge when its plane is nearer there by more than this
    #: (NPC depth): faces meeting the edge at one of its ends are at its depth there, and
    #: coplanar faces at its depth along it.
    edge_depth: float = 1e-9

    #: A face whose projection's area is below this times its perimeter squared (NPC) is
    #: seen edge-on, turning neither side to the viewer: a sliver a billionth of its size
    #: wide, the rounding of a face exactly along the line of sight (an isometric view of a
    #: box's rim), whose sign says nothing.
    face_edge_on: float = 1e-9

    #: Pieces of an edge shorter than this many pixels are dropped: the rounding where an
    #: edge enters a face that hides it at one of its ends (a piece of about
    #: ``edge_on_line`` over the sine of their angle), a thousandth of a pixel at most,
    #: below every file's grid.
    edge_piece: float = 1e-3

    # ---- textures of a drawing (export/textures.py), device pixels --------------------------

    #: A perspective view's texture image is split into tiles until each tile's affine
    #: placement is within this many pixels of the texture's true (projective) place
    #: everywhere on it: a third of a pixel, below what the clients' anti-aliasing shows.
    vector_texture_error: float = 1.0 / 3.0


TOL = Tolerances()
