#version 460
// Fan vertices straight from the classify pass (already in clip space).
layout(location = 0) in vec4 inClip;
layout(location = 1) in vec3 inAttr;
layout(location = 2) in uint inId;
layout(location = 0) out float outFront;              // Sf, perspective-correct (front face)
layout(location = 1) out vec2 outBack;  // Sb w_front / w_back, w_front / w_back (see volume_classify.comp)
layout(location = 2) flat out uint outId;

void main() {
  gl_Position = inClip;
  outFront = inAttr.x;
  outBack = inAttr.yz;
  outId = inId;
}
