<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="3"/></integrator>
    <sensor type="fisheye">
        <string name="lens" value='{"model": "equidistant", "image_size": [1024, 1024], "principal_point": [511.5, 511.5], "fov_deg": 185.0, "params": {"f": 304.45428698670514}}'/>
        <transform name="to_world"><matrix value="-0.56799442990102278 0.079826411284598692 0.8191520442889918 -3.2000000000000002 0.032521994040791855 -0.99233108540260861 0.11925324669497094 0 0.82238959593675731 0.094375637773225093 0.56104241505422225 -0.5 0 0 0 1"/></transform>
        <sampler type="stratified"><integer name="sample_count" value="64"/></sampler>
        <film type="hdrfilm"><integer name="width" value="1024"/><integer name="height" value="1024"/><string name="pixel_format" value="rgb"/><rfilter type="tent"/></film>
    </sensor>
    <shape type="rectangle" id="wall_000_floor">
        <transform name="to_world"><matrix value="6 0 0 0 0 0 -1 1.5 0 1.5 0 0 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <texture type="linepattern" name="reflectance"><string name="spec" value='{"c": [0.0, 1.5, 0.0], "ea": [6.0, 0.0, 0.0], "eb": [0.0, 0.0, 1.5], "bg": 0.4, "layers": [{"kind": "checker", "n": [24, 6], "box": [-1.0, 1.0, -1.0, 1.0], "lo": 0.32, "hi": 0.5}, {"kind": "noise", "scale": [0.2, 0.05], "weight": [1.0, 0.5], "amp": 0.1, "seed": 5}, {"kind": "glines3", "origin": [-6.0, 1.5, -1.0], "along": [1.0, 0.0, 0.0], "step": [0.0, 0.0, 0.5], "count": 5, "angle": 0.00656913068886212, "eye": [-3.2, 0.0, -0.5], "value": 0.08}, {"kind": "glines3", "origin": [-5.5, 1.5, -1.5], "along": [0.0, 0.0, 1.0], "step": [0.5, 0.0, 0.0], "count": 23, "angle": 0.00656913068886212, "eye": [-3.2, 0.0, -0.5], "value": 0.08}, {"kind": "glines3", "origin": [-6.0, 1.5, 1.0], "along": [1.0, 0.0, 1.0], "step": [0.25, 0.0, -0.25], "count": 29, "angle": 0.00656913068886212, "eye": [-3.2, 0.0, -0.5], "value": 0.12}], "material": "diffuse"}'/></texture>
            </bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_001_ceiling">
        <transform name="to_world"><matrix value="0 6 0 0 0 0 1 -1.3 1.5 0 0 0 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <texture type="linepattern" name="reflectance"><string name="spec" value='{"c": [0.0, -1.3, 0.0], "ea": [0.0, 0.0, 1.5], "eb": [6.0, 0.0, 0.0], "bg": 0.8, "layers": [{"kind": "noise", "scale": [0.4, 0.08], "weight": [1.0, 0.5], "amp": 0.06, "seed": 1}, {"kind": "glines3", "origin": [-6.0, -1.3, -0.9], "along": [1.0, 0.0, 0.0], "step": [0.0, 0.0, 0.6], "count": 4, "angle": 0.00656913068886212, "eye": [-3.2, 0.0, -0.5], "value": 0.3}, {"kind": "glines3", "origin": [-5.4, -1.3, -1.5], "along": [0.0, 0.0, 1.0], "step": [0.6, 0.0, 0.0], "count": 19, "angle": 0.00656913068886212, "eye": [-3.2, 0.0, -0.5], "value": 0.3}], "material": "diffuse"}'/></texture>
            </bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_002_+z">
        <transform name="to_world"><matrix value="0 6 0 0 1.3999999999999999 0 0 0.099999999999999978 0 0 -1 1.5 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <texture type="linepattern" name="reflectance"><string name="spec" value='{"c": [0.0, 0.09999999999999998, 1.5], "ea": [0.0, 1.4, 0.0], "eb": [6.0, 0.0, 0.0], "bg": 0.4, "layers": [{"kind": "noise", "scale": [0.4, 0.08], "weight": [1.0, 0.5], "amp": 0.2, "seed": 2}], "material": "diffuse"}'/></texture>
            </bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_003_-z">
        <transform name="to_world"><matrix value="6 0 0 0 0 1.3999999999999999 0 0.099999999999999978 0 0 1 -1.5 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <texture type="linepattern" name="reflectance"><string name="spec" value='{"c": [0.0, 0.09999999999999998, -1.5], "ea": [6.0, 0.0, 0.0], "eb": [0.0, 1.4, 0.0], "bg": 0.4, "layers": [{"kind": "noise", "scale": [0.4, 0.08], "weight": [1.0, 0.5], "amp": 0.2, "seed": 3}], "material": "diffuse"}'/></texture>
            </bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_004_+x">
        <transform name="to_world"><matrix value="0 0 -1 6 0 1.3999999999999999 0 0.099999999999999978 1.5 0 0 0 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <texture type="linepattern" name="reflectance"><string name="spec" value='{"c": [6.0, 0.09999999999999998, 0.0], "ea": [0.0, 0.0, 1.5], "eb": [0.0, 1.4, 0.0], "bg": 0.7, "layers": [{"kind": "noise", "scale": [0.4, 0.08], "weight": [1.0, 0.5], "amp": 0.2, "seed": 4}], "material": "diffuse"}'/></texture>
            </bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_005_-x">
        <transform name="to_world"><matrix value="0 0 1 -6 1.3999999999999999 0 0 0.099999999999999978 0 1.5 0 0 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <texture type="linepattern" name="reflectance"><string name="spec" value='{"c": [-6.0, 0.09999999999999998, 0.0], "ea": [0.0, 1.4, 0.0], "eb": [0.0, 0.0, 1.5], "bg": 0.7, "layers": [{"kind": "noise", "scale": [0.4, 0.08], "weight": [1.0, 0.5], "amp": 0.2, "seed": 5}], "material": "diffuse"}'/></texture>
            </bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_006_light0">
        <transform name="to_world"><matrix value="0 0.25 0 -5.0999999999999996 0 0 1 -1.29 0.25 0 0 0 0 0 0 1"/></transform>
        <emitter type="area"><float name="radiance" value="60.0"/></emitter>
        <bsdf type="diffuse"><float name="reflectance" value="0.0"/></bsdf>
    </shape>
    <shape type="rectangle" id="wall_007_light1">
        <transform name="to_world"><matrix value="0 0.25 0 -2.7000000000000002 0 0 1 -1.29 0.25 0 0 0 0 0 0 1"/></transform>
        <emitter type="area"><float name="radiance" value="60.0"/></emitter>
        <bsdf type="diffuse"><float name="reflectance" value="0.0"/></bsdf>
    </shape>
    <shape type="rectangle" id="wall_008_light2">
        <transform name="to_world"><matrix value="0 0.25 0 -0.29999999999999999 0 0 1 -1.29 0.25 0 0 0 0 0 0 1"/></transform>
        <emitter type="area"><float name="radiance" value="60.0"/></emitter>
        <bsdf type="diffuse"><float name="reflectance" value="0.0"/></bsdf>
    </shape>
    <shape type="rectangle" id="wall_009_light3">
        <transform name="to_world"><matrix value="0 0.25 0 2.1000000000000001 0 0 1 -1.29 0.25 0 0 0 0 0 0 1"/></transform>
        <emitter type="area"><float name="radiance" value="60.0"/></emitter>
        <bsdf type="diffuse"><float name="reflectance" value="0.0"/></bsdf>
    </shape>
    <shape type="rectangle" id="wall_010_light4">
        <transform name="to_world"><matrix value="0 0.25 0 4.5 0 0 1 -1.29 0.25 0 0 0 0 0 0 1"/></transform>
        <emitter type="area"><float name="radiance" value="60.0"/></emitter>
        <bsdf type="diffuse"><float name="reflectance" value="0.0"/></bsdf>
    </shape>
    <shape type="rectangle" id="wall_011_door1_2+_leaf">
        <transform name="to_world"><matrix value="0.46999999999999997 0 0 -3.9500000000000002 0 1.0600000000000001 0 0.43999999999999995 0 0 1 1.4950000000000001 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <texture type="linepattern" name="reflectance"><string name="spec" value='{"c": [-3.95, 0.43999999999999995, 1.495], "ea": [0.47, 0.0, 0.0], "eb": [0.0, 1.06, 0.0], "bg": 0.2, "layers": [{"kind": "noise", "scale": [0.3, 0.02], "weight": [0.5, 1.0], "amp": 0.25, "seed": 101}], "material": "diffuse"}'/></texture>
            </bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_012_door1_2+_jambL+0">
        <transform name="to_world"><matrix value="0 0 1 -4.4000000000000004 1.05 0 0 0.44999999999999996 0 0.012499999999999956 0 1.4875 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_013_door1_2+_jambL-0">
        <transform name="to_world"><matrix value="0 0 -1 -4.5 0 1.05 0 0.44999999999999996 0.012499999999999956 0 0 1.4875 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_014_door1_2+_jambL-2">
        <transform name="to_world"><matrix value="0 0.049999999999999822 0 -4.4500000000000002 1.05 0 0 0.44999999999999996 0 0 -1 1.4750000000000001 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_015_door1_2+_jambR+0">
        <transform name="to_world"><matrix value="0 0 1 -3.4000000000000004 1.05 0 0 0.44999999999999996 0 0.012499999999999956 0 1.4875 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_016_door1_2+_jambR-0">
        <transform name="to_world"><matrix value="0 0 -1 -3.5 0 1.05 0 0.44999999999999996 0.012499999999999956 0 0 1.4875 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_017_door1_2+_jambR-2">
        <transform name="to_world"><matrix value="0 0.050000000000000044 0 -3.4500000000000002 1.05 0 0 0.44999999999999996 0 0 -1 1.4750000000000001 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_018_door1_2+_head+0">
        <transform name="to_world"><matrix value="0 0 1 -3.4000000000000004 0.049999999999999989 0 0 -0.65000000000000013 0 0.012499999999999956 0 1.4875 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_019_door1_2+_head-0">
        <transform name="to_world"><matrix value="0 0 -1 -4.5 0 0.049999999999999989 0 -0.65000000000000013 0.012499999999999956 0 0 1.4875 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_020_door1_2+_head+1">
        <transform name="to_world"><matrix value="0 0.55000000000000004 0 -3.9500000000000002 0 0 1 -0.60000000000000009 0.012499999999999956 0 0 1.4875 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_021_door1_2+_head-1">
        <transform name="to_world"><matrix value="0.55000000000000004 0 0 -3.9500000000000002 0 0 -1 -0.70000000000000018 0 0.012499999999999956 0 1.4875 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_022_door1_2+_head-2">
        <transform name="to_world"><matrix value="0 0.55000000000000004 0 -3.9500000000000002 0.049999999999999989 0 0 -0.65000000000000013 0 0 -1 1.4750000000000001 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_023_door2_2+_leaf">
        <transform name="to_world"><matrix value="0.47000000000000008 0 0 1.6499999999999999 0 1.0600000000000001 0 0.43999999999999995 0 0 1 1.4950000000000001 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <texture type="linepattern" name="reflectance"><string name="spec" value='{"c": [1.65, 0.43999999999999995, 1.495], "ea": [0.4700000000000001, 0.0, 0.0], "eb": [0.0, 1.06, 0.0], "bg": 0.2, "layers": [{"kind": "noise", "scale": [0.3, 0.02], "weight": [0.5, 1.0], "amp": 0.25, "seed": 102}], "material": "diffuse"}'/></texture>
            </bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_024_door2_2+_jambL+0">
        <transform name="to_world"><matrix value="0 0 1 1.2 1.05 0 0 0.44999999999999996 0 0.012499999999999956 0 1.4875 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_025_door2_2+_jambL-0">
        <transform name="to_world"><matrix value="0 0 -1 1.0999999999999999 0 1.05 0 0.44999999999999996 0.012499999999999956 0 0 1.4875 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_026_door2_2+_jambL-2">
        <transform name="to_world"><matrix value="0 0.050000000000000044 0 1.1499999999999999 1.05 0 0 0.44999999999999996 0 0 -1 1.4750000000000001 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_027_door2_2+_jambR+0">
        <transform name="to_world"><matrix value="0 0 1 2.2000000000000002 1.05 0 0 0.44999999999999996 0 0.012499999999999956 0 1.4875 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_028_door2_2+_jambR-0">
        <transform name="to_world"><matrix value="0 0 -1 2.1000000000000005 0 1.05 0 0.44999999999999996 0.012499999999999956 0 0 1.4875 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_029_door2_2+_jambR-2">
        <transform name="to_world"><matrix value="0 0.050000000000000044 0 2.1500000000000004 1.05 0 0 0.44999999999999996 0 0 -1 1.4750000000000001 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_030_door2_2+_head+0">
        <transform name="to_world"><matrix value="0 0 1 2.2000000000000002 0.049999999999999989 0 0 -0.65000000000000013 0 0.012499999999999956 0 1.4875 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_031_door2_2+_head-0">
        <transform name="to_world"><matrix value="0 0 -1 1.0999999999999996 0 0.049999999999999989 0 -0.65000000000000013 0.012499999999999956 0 0 1.4875 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_032_door2_2+_head+1">
        <transform name="to_world"><matrix value="0 0.55000000000000016 0 1.6499999999999999 0 0 1 -0.60000000000000009 0.012499999999999956 0 0 1.4875 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_033_door2_2+_head-1">
        <transform name="to_world"><matrix value="0.55000000000000016 0 0 1.6499999999999999 0 0 -1 -0.70000000000000018 0 0.012499999999999956 0 1.4875 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_034_door2_2+_head-2">
        <transform name="to_world"><matrix value="0 0.55000000000000016 0 1.6499999999999999 0.049999999999999989 0 0 -0.65000000000000013 0 0 -1 1.4750000000000001 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_035_door1_2-_leaf">
        <transform name="to_world"><matrix value="0.47000000000000003 0 0 -0.45000000000000001 0 1.0600000000000001 0 0.43999999999999995 0 0 1 -1.4950000000000001 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <texture type="linepattern" name="reflectance"><string name="spec" value='{"c": [-0.45, 0.43999999999999995, -1.495], "ea": [0.47000000000000003, 0.0, 0.0], "eb": [0.0, 1.06, 0.0], "bg": 0.2, "layers": [{"kind": "noise", "scale": [0.3, 0.02], "weight": [0.5, 1.0], "amp": 0.25, "seed": 103}], "material": "diffuse"}'/></texture>
            </bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_036_door1_2-_jambL+0">
        <transform name="to_world"><matrix value="0 0 1 -0.89999999999999991 1.05 0 0 0.44999999999999996 0 0.012499999999999956 0 -1.4875 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_037_door1_2-_jambL-0">
        <transform name="to_world"><matrix value="0 0 -1 -1 0 1.05 0 0.44999999999999996 0.012499999999999956 0 0 -1.4875 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_038_door1_2-_jambL+2">
        <transform name="to_world"><matrix value="0.049999999999999989 0 0 -0.94999999999999996 0 1.05 0 0.44999999999999996 0 0 1 -1.4750000000000001 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_039_door1_2-_jambR+0">
        <transform name="to_world"><matrix value="0 0 1 0.10000000000000001 1.05 0 0 0.44999999999999996 0 0.012499999999999956 0 -1.4875 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_040_door1_2-_jambR-0">
        <transform name="to_world"><matrix value="0 0 -1 0 0 1.05 0 0.44999999999999996 0.012499999999999956 0 0 -1.4875 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_041_door1_2-_jambR+2">
        <transform name="to_world"><matrix value="0.050000000000000003 0 0 0.050000000000000003 0 1.05 0 0.44999999999999996 0 0 1 -1.4750000000000001 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_042_door1_2-_head+0">
        <transform name="to_world"><matrix value="0 0 1 0.10000000000000003 0.049999999999999989 0 0 -0.65000000000000013 0 0.012499999999999956 0 -1.4875 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_043_door1_2-_head-0">
        <transform name="to_world"><matrix value="0 0 -1 -1 0 0.049999999999999989 0 -0.65000000000000013 0.012499999999999956 0 0 -1.4875 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_044_door1_2-_head+1">
        <transform name="to_world"><matrix value="0 0.55000000000000004 0 -0.45000000000000001 0 0 1 -0.60000000000000009 0.012499999999999956 0 0 -1.4875 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_045_door1_2-_head-1">
        <transform name="to_world"><matrix value="0.55000000000000004 0 0 -0.45000000000000001 0 0 -1 -0.70000000000000018 0 0.012499999999999956 0 -1.4875 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_046_door1_2-_head+2">
        <transform name="to_world"><matrix value="0.55000000000000004 0 0 -0.45000000000000001 0 0.049999999999999989 0 -0.65000000000000013 0 0 1 -1.4750000000000001 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_047_door1_0+_leaf">
        <transform name="to_world"><matrix value="0 0 -1 5.9950000000000001 0 1.0600000000000001 0 0.43999999999999995 0.47000000000000003 0 0 0 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <texture type="linepattern" name="reflectance"><string name="spec" value='{"c": [5.995, 0.43999999999999995, 0.0], "ea": [0.0, 0.0, 0.47000000000000003], "eb": [0.0, 1.06, 0.0], "bg": 0.2, "layers": [{"kind": "noise", "scale": [0.3, 0.02], "weight": [0.5, 1.0], "amp": 0.25, "seed": 104}], "material": "diffuse"}'/></texture>
            </bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_048_door1_0+_jambL-0">
        <transform name="to_world"><matrix value="0 0 -1 5.9749999999999996 0 1.05 0 0.44999999999999996 0.050000000000000017 0 0 -0.5 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_049_door1_0+_jambL+2">
        <transform name="to_world"><matrix value="0.012500000000000178 0 0 5.9874999999999998 0 1.05 0 0.44999999999999996 0 0 1 -0.44999999999999996 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_050_door1_0+_jambL-2">
        <transform name="to_world"><matrix value="0 0.012500000000000178 0 5.9874999999999998 1.05 0 0 0.44999999999999996 0 0 -1 -0.55000000000000004 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_051_door1_0+_jambR-0">
        <transform name="to_world"><matrix value="0 0 -1 5.9749999999999996 0 1.05 0 0.44999999999999996 0.050000000000000017 0 0 0.5 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_052_door1_0+_jambR+2">
        <transform name="to_world"><matrix value="0.012500000000000178 0 0 5.9874999999999998 0 1.05 0 0.44999999999999996 0 0 1 0.55000000000000004 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_053_door1_0+_jambR-2">
        <transform name="to_world"><matrix value="0 0.012500000000000178 0 5.9874999999999998 1.05 0 0 0.44999999999999996 0 0 -1 0.44999999999999996 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_054_door1_0+_head-0">
        <transform name="to_world"><matrix value="0 0 -1 5.9749999999999996 0 0.049999999999999989 0 -0.65000000000000013 0.55000000000000004 0 0 0 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_055_door1_0+_head+1">
        <transform name="to_world"><matrix value="0 0.012500000000000178 0 5.9874999999999998 0 0 1 -0.60000000000000009 0.55000000000000004 0 0 0 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_056_door1_0+_head-1">
        <transform name="to_world"><matrix value="0.012500000000000178 0 0 5.9874999999999998 0 0 -1 -0.70000000000000018 0 0.55000000000000004 0 0 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_057_door1_0+_head+2">
        <transform name="to_world"><matrix value="0.012500000000000178 0 0 5.9874999999999998 0 0.049999999999999989 0 -0.65000000000000013 0 0 1 0.55000000000000004 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_058_door1_0+_head-2">
        <transform name="to_world"><matrix value="0 0.012500000000000178 0 5.9874999999999998 0.049999999999999989 0 0 -0.65000000000000013 0 0 -1 -0.55000000000000004 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_059_base2+1_0+0">
        <transform name="to_world"><matrix value="0 0 1 -4.5 0.060000000000000053 0 0 1.4399999999999999 0 0.0074999999999999512 0 1.4925000000000002 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_060_base2+1_0-0">
        <transform name="to_world"><matrix value="0 0 -1 -6 0 0.060000000000000053 0 1.4399999999999999 0.0074999999999999512 0 0 1.4925000000000002 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_061_base2+1_0-1">
        <transform name="to_world"><matrix value="0.75 0 0 -5.25 0 0 -1 1.3799999999999999 0 0.0074999999999999512 0 1.4925000000000002 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_062_base2+1_0-2">
        <transform name="to_world"><matrix value="0 0.75 0 -5.25 0.060000000000000053 0 0 1.4399999999999999 0 0 -1 1.4850000000000003 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_063_base2+1_1+0">
        <transform name="to_world"><matrix value="0 0 1 1.1000000000000001 0.060000000000000053 0 0 1.4399999999999999 0 0.0074999999999999512 0 1.4925000000000002 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_064_base2+1_1-0">
        <transform name="to_world"><matrix value="0 0 -1 -3.3999999999999999 0 0.060000000000000053 0 1.4399999999999999 0.0074999999999999512 0 0 1.4925000000000002 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_065_base2+1_1-1">
        <transform name="to_world"><matrix value="2.25 0 0 -1.1499999999999999 0 0 -1 1.3799999999999999 0 0.0074999999999999512 0 1.4925000000000002 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_066_base2+1_1-2">
        <transform name="to_world"><matrix value="0 2.25 0 -1.1499999999999999 0.060000000000000053 0 0 1.4399999999999999 0 0 -1 1.4850000000000003 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_067_base2+1_2+0">
        <transform name="to_world"><matrix value="0 0 1 6 0.060000000000000053 0 0 1.4399999999999999 0 0.0074999999999999512 0 1.4925000000000002 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_068_base2+1_2-0">
        <transform name="to_world"><matrix value="0 0 -1 2.1999999999999997 0 0.060000000000000053 0 1.4399999999999999 0.0074999999999999512 0 0 1.4925000000000002 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_069_base2+1_2-1">
        <transform name="to_world"><matrix value="1.8999999999999999 0 0 4.0999999999999996 0 0 -1 1.3799999999999999 0 0.0074999999999999512 0 1.4925000000000002 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_070_base2+1_2-2">
        <transform name="to_world"><matrix value="0 1.8999999999999999 0 4.0999999999999996 0.060000000000000053 0 0 1.4399999999999999 0 0 -1 1.4850000000000003 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_071_base2-1_0+0">
        <transform name="to_world"><matrix value="0 0 1 -1 0.060000000000000053 0 0 1.4399999999999999 0 0.0074999999999999512 0 -1.4925000000000002 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_072_base2-1_0-0">
        <transform name="to_world"><matrix value="0 0 -1 -6 0 0.060000000000000053 0 1.4399999999999999 0.0074999999999999512 0 0 -1.4925000000000002 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_073_base2-1_0-1">
        <transform name="to_world"><matrix value="2.5 0 0 -3.5 0 0 -1 1.3799999999999999 0 0.0074999999999999512 0 -1.4925000000000002 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_074_base2-1_0+2">
        <transform name="to_world"><matrix value="2.5 0 0 -3.5 0 0.060000000000000053 0 1.4399999999999999 0 0 1 -1.4850000000000003 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_075_base2-1_1+0">
        <transform name="to_world"><matrix value="0 0 1 6 0.060000000000000053 0 0 1.4399999999999999 0 0.0074999999999999512 0 -1.4925000000000002 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_076_base2-1_1-0">
        <transform name="to_world"><matrix value="0 0 -1 0.099999999999999645 0 0.060000000000000053 0 1.4399999999999999 0.0074999999999999512 0 0 -1.4925000000000002 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_077_base2-1_1-1">
        <transform name="to_world"><matrix value="2.9500000000000002 0 0 3.0499999999999998 0 0 -1 1.3799999999999999 0 0.0074999999999999512 0 -1.4925000000000002 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_078_base2-1_1+2">
        <transform name="to_world"><matrix value="2.9500000000000002 0 0 3.0499999999999998 0 0.060000000000000053 0 1.4399999999999999 0 0 1 -1.4850000000000003 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_079_base0+1_0-0">
        <transform name="to_world"><matrix value="0 0 -1 5.9849999999999994 0 0.060000000000000053 0 1.4399999999999999 0.46750000000000003 0 0 -1.0175000000000001 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_080_base0+1_0-1">
        <transform name="to_world"><matrix value="0.0074999999999998401 0 0 5.9924999999999997 0 0 -1 1.3799999999999999 0 0.46750000000000003 0 -1.0175000000000001 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_081_base0+1_0+2">
        <transform name="to_world"><matrix value="0.0074999999999998401 0 0 5.9924999999999997 0 0.060000000000000053 0 1.4399999999999999 0 0 1 -0.55000000000000004 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_082_base0+1_0-2">
        <transform name="to_world"><matrix value="0 0.0074999999999998401 0 5.9924999999999997 0.060000000000000053 0 0 1.4399999999999999 0 0 -1 -1.4850000000000001 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_083_base0+1_1-0">
        <transform name="to_world"><matrix value="0 0 -1 5.9849999999999994 0 0.060000000000000053 0 1.4399999999999999 0.46750000000000003 0 0 1.0175000000000001 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_084_base0+1_1-1">
        <transform name="to_world"><matrix value="0.0074999999999998401 0 0 5.9924999999999997 0 0 -1 1.3799999999999999 0 0.46750000000000003 0 1.0175000000000001 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_085_base0+1_1+2">
        <transform name="to_world"><matrix value="0.0074999999999998401 0 0 5.9924999999999997 0 0.060000000000000053 0 1.4399999999999999 0 0 1 1.4850000000000001 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_086_base0+1_1-2">
        <transform name="to_world"><matrix value="0 0.0074999999999998401 0 5.9924999999999997 0.060000000000000053 0 0 1.4399999999999999 0 0 -1 0.55000000000000004 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_087_base0-1_0+0">
        <transform name="to_world"><matrix value="0 0 1 -5.9849999999999994 0.060000000000000053 0 0 1.4399999999999999 0 1.4850000000000001 0 0 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_088_base0-1_0-1">
        <transform name="to_world"><matrix value="0.0074999999999998401 0 0 -5.9924999999999997 0 0 -1 1.3799999999999999 0 1.4850000000000001 0 0 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_089_base0-1_0+2">
        <transform name="to_world"><matrix value="0.0074999999999998401 0 0 -5.9924999999999997 0 0.060000000000000053 0 1.4399999999999999 0 0 1 1.4850000000000001 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_090_base0-1_0-2">
        <transform name="to_world"><matrix value="0 0.0074999999999998401 0 -5.9924999999999997 0.060000000000000053 0 0 1.4399999999999999 0 0 -1 -1.4850000000000001 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_091_cabinet+0">
        <transform name="to_world"><matrix value="0 0.092976017582953874 0.90630778703665005 -1.53747688518534 0.5 0 0 1 0 0.199387713148063 -0.42261826174069944 0.78095269530372013 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.25"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_092_cabinet-0">
        <transform name="to_world"><matrix value="0.092976017582953874 0 -0.90630778703665005 -2.2625231148146598 0 0.5 0 1 0.199387713148063 0 0.42261826174069944 1.1190473046962797 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.25"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_093_cabinet-1">
        <transform name="to_world"><matrix value="0.36252311481465999 0.092976017582953874 0 -1.8999999999999999 0 0 -1 0.5 -0.16904730469627979 0.199387713148063 0 0.94999999999999996 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.5"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_094_cabinet+2">
        <transform name="to_world"><matrix value="0.36252311481465999 0 0.42261826174069944 -1.807023982417046 0 0.5 -0 1 -0.16904730469627979 0 0.90630778703664994 1.149387713148063 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.12"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_095_cabinet-2">
        <transform name="to_world"><matrix value="0 0.36252311481465999 -0.42261826174069944 -1.9929760175829538 0.5 0 0 1 0 -0.16904730469627979 -0.90630778703664994 0.75061228685193693 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.25"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_096_carton+0">
        <transform name="to_world"><matrix value="-0.050182984077232352 -0.12313229506513167 0.73063084796915945 -2.0173422880077103 0.16242432119206185 -0.038127411053092176 0.22538256715710547 1.2994482677548458 8.9411420834295243e-05 0.15292069329682592 0.64450078542817923 -0.73887480364295521 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.62"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_097_carton-0">
        <transform name="to_world"><matrix value="-0.12313229506513167 -0.050182984077232352 -0.73063084796915945 -2.38265771199229 -0.038127411053092176 0.16242432119206185 -0.22538256715710547 1.1867569841762933 0.15292069329682592 8.9411420834295243e-05 -0.64450078542817923 -1.0611251963570449 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.62"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_098_carton+1">
        <transform name="to_world"><matrix value="-0.12313229506513167 0.18265771199228986 -0.29519402398371969 -2.2501829840772327 -0.038127411053092176 0.056345641789276368 0.95543718348271667 1.4055269471576315 0.15292069329682592 0.16112519635704481 0.00052594953431937114 -0.89991058857916573 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.5"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_099_carton-1">
        <transform name="to_world"><matrix value="0.18265771199228986 -0.12313229506513167 0.29519402398371969 -2.1498170159227676 0.056345641789276368 -0.038127411053092176 -0.95543718348271667 1.0806783047735076 0.16112519635704481 0.15292069329682592 -0.00052594953431937114 -0.90008941142083432 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.7"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_100_carton+2">
        <transform name="to_world"><matrix value="0.18265771199228986 -0.050182984077232352 -0.61566147532565829 -2.3231322950651316 0.056345641789276368 0.16242432119206185 -0.19063705526546085 1.2049752149124773 0.16112519635704481 8.9411420834295243e-05 0.76460346648412947 -0.74707930670317413 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.62"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_101_carton-2">
        <transform name="to_world"><matrix value="-0.050182984077232352 0.18265771199228986 0.61566147532565829 -2.0768677049348687 0.16242432119206185 0.056345641789276368 0.19063705526546085 1.2812300370186618 8.9411420834295243e-05 0.16112519635704481 -0.76460346648412947 -1.052920693296826 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.62"/></bsdf>
        </bsdf>
    </shape>
    <shape type="sphere" id="object_ball">
        <transform name="to_world"><matrix value="0.17999999999999999 0 0 -4.2999999999999998 0 0.17999999999999999 0 1.3200000000000001 0 0 0.17999999999999999 0.69999999999999996 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.75"/></bsdf>
        </bsdf>
    </shape>
    <shape type="sphere" id="object_globe">
        <transform name="to_world"><matrix value="0.14999999999999999 0 0 -1.8999999999999999 0 0.14999999999999999 0 0.34999999999999998 0 0 0.14999999999999999 0.94999999999999996 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.8"/></bsdf>
        </bsdf>
    </shape>
</scene>
