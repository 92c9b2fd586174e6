<?xml version="1.0"?>
<opencv_storage>
<image_width>1600</image_width><image_height>1200</image_height>
<distortion_model>equidistant</distortion_model>
<camera_matrix type_id="opencv-matrix"><rows>3</rows><cols>3</cols><dt>d</dt><data>800. 0. 801. 0. 802. 598. 0. 0. 1.</data></camera_matrix>
<distortion_coefficients type_id="opencv-matrix"><rows>4</rows><cols>1</cols><dt>d</dt><data>0.05 -0.02 0.004 -0.001</data></distortion_coefficients>
</opencv_storage>
