# Pictures of every scene in scenes/ (OBJ with its .mtl and textures, glTF), as PNG and SVG,
# remade when a scene or any file it reads changes, several at a time with make -j.
#
#   make -j4                       # everything missing or out of date
#   make -j4 SIZE=1920x1080        # variables on the command line
#   touch scenes/wood.jpg && make  # remakes exactly the pictures that read that texture
#
# Each render writes a depfile beside its picture (--depfile, gcc -MD's format) naming the
# files it read; make reads them back with -include, so a texture or a .mtl is a
# prerequisite without being written here.

RENDER ?= render
SIZE ?= 800x600
VIEW ?= isometric
FLAGS = --view $(VIEW) --size $(SIZE) --quiet

SCENES := $(wildcard scenes/*.obj scenes/*.glb scenes/*.gltf)
NAMES := $(basename $(notdir $(SCENES)))
PICTURES := $(NAMES:%=pictures/%.png) $(NAMES:%=pictures/%.svg)

all: $(PICTURES)

pictures/%.png: scenes/%.obj | pictures
	$(RENDER) $< -o $@ --depfile $@.d $(FLAGS)
pictures/%.png: scenes/%.glb | pictures
	$(RENDER) $< -o $@ --depfile $@.d $(FLAGS)
pictures/%.png: scenes/%.gltf | pictures
	$(RENDER) $< -o $@ --depfile $@.d $(FLAGS)

# the exact visible fragments, for documents
pictures/%.svg: scenes/%.obj | pictures
	$(RENDER) $< -o $@ --depfile $@.d --hsr bsp $(FLAGS)
pictures/%.svg: scenes/%.glb | pictures
	$(RENDER) $< -o $@ --depfile $@.d --hsr bsp $(FLAGS)
pictures/%.svg: scenes/%.gltf | pictures
	$(RENDER) $< -o $@ --depfile $@.d --hsr bsp $(FLAGS)

pictures:
	mkdir -p $@

clean:
	rm -rf pictures

.PHONY: all clean
-include $(PICTURES:=.d)
