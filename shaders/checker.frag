#version 330 core
// A 3D checkerboard computed from the model-space position, so it sticks to the object.
in vec3 v_position_model;
uniform float cells_per_unit;
uniform vec3 color_a;
uniform vec3 color_b;
out vec4 frag_color;

void main() {
    ivec3 cell = ivec3(floor(v_position_model * cells_per_unit));
    bool odd = ((cell.x + cell.y + cell.z) & 1) == 1;
    frag_color = vec4(odd ? color_a : color_b, 1.0);
}
