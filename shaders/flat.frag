#version 330 core
// One colour for every fragment.
uniform vec4 color;
out vec4 frag_color;

void main() {
    frag_color = color;
}
