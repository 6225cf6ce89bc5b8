# face: morphable models, importers and the built-in head -- issue 3. An
# interface library until then, so the module map is in place.
add_library(posetalk_face INTERFACE)
