"""Domain code more than one service needs: geodesy, the polar grid and its beeps, route lines, images and the
camera frames built from them, the rig."""
