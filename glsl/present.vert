#version 460
// nebel view: one triangle covering the swapchain image (the present pass needs no per-vertex data).
void main() {
  vec2 uv = vec2((gl_VertexIndex << 1) & 2, gl_VertexIndex & 2);  // (0,0) (2,0) (0,2)
  gl_Position = vec4(uv * 2.0 - 1.0, 0.0, 1.0);
}
