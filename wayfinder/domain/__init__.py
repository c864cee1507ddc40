"""Domain code more than one service needs: geodesy, the polar grid and its announcement rule, route lines, images
and the camera frames built from them, the rig."""
