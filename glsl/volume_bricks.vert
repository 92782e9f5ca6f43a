#version 460
// Brick silhouettes from the classify pass: clip position, and the brick's record as a flat attribute.
layout(location = 0) in vec4 inClip;
layout(location = 1) in uvec4 inBrick;
layout(location = 0) flat out uvec4 outBrick;

void main() {
  gl_Position = inClip;
  outBrick = inBrick;
}
