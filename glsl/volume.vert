#version 460
// Fan vertices straight from the classify pass (already in clip space).
layout(location = 0) in vec4 inClip;
layout(location = 1) in vec3 inAttr;
layout(location = 2) in uint inId;
layout(location = 0) out vec3 outAttr;  // perspective-correct: Sf, Sb, l
layout(location = 1) flat out uint outId;

void main() {
  gl_Position = inClip;
  outAttr = inAttr;
  outId = inId;
}
