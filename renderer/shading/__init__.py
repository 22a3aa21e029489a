"""The shade stage and what it uses: lights, illumination, textures, normals, attributes, outlines."""
