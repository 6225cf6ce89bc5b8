# Writes OUT, a C++ file holding every data/speakers/*.json (in DIR) as a
# string, so the built-in speakers travel inside the binary.
file(GLOB files "${DIR}/*.json")
list(SORT files)
set(texts "")
set(names "")
set(count 0)
foreach(f IN LISTS files)
  file(READ "${f}" text)
  get_filename_component(name "${f}" NAME_WE)
  string(APPEND texts "    R\"posetalk_json(${text})posetalk_json\",\n")
  string(APPEND names "    \"${name}\",\n")
  math(EXPR count "${count} + 1")
endforeach()
file(WRITE "${OUT}.new" "// Generated from data/speakers/*.json by src/data/embed_speakers.cmake.
namespace posetalk {
extern const char* const kBuiltinSpeakerFiles[] = {\n${texts}    nullptr};
extern const char* const kBuiltinSpeakerNames[] = {\n${names}    nullptr};
extern const int kBuiltinSpeakerCount = ${count};
}  // namespace posetalk
")
file(COPY_FILE "${OUT}.new" "${OUT}" ONLY_IF_DIFFERENT)
