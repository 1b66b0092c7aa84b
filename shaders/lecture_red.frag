// The lecture's fragment shader: every fragment red.
out vec4 fColor;

void main () {
    // No matter what, color the pixel red!
    fColor = vec4(1.0, 0.0, 0.0, 1.0);
}
