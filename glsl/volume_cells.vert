#version 460
// Cell silhouettes from the classify pass: clip position, and the cell's values and lattice
// coordinate as flat attributes.
layout(location = 0) in vec4 inClip;
layout(location = 1) in vec4 inValuesLo;
layout(location = 2) in vec4 inValuesHi;
layout(location = 3) in uint inCell;
layout(location = 4) in uint inCellIndex;
layout(location = 0) flat out vec4 outValuesLo;
layout(location = 1) flat out vec4 outValuesHi;
layout(location = 2) flat out uint outCell;
layout(location = 3) flat out uint outCellIndex;

void main() {
  gl_Position = inClip;
  outValuesLo = inValuesLo;
  outValuesHi = inValuesHi;
  outCell = inCell;
  outCellIndex = inCellIndex;
}
