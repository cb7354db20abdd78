<scene version="3.0.0">
    <integrator type="path"><integer name="max_depth" value="3"/></integrator>
    <sensor type="fisheye">
        <string name="lens" value='{"model": "equidistant", "image_size": [1024, 1024], "principal_point": [511.5, 511.5], "fov_deg": 185.0, "params": {"f": 304.45428698670514}}'/>
        <transform name="to_world"><matrix value="-0.93209001340955955 -0.24046547677942759 -0.27089584969026309 -0.28786445246725689 0.3572450875798503 -0.73386595330847515 -0.57776873398852957 0.24958886042637213 -0.059867806893456339 -0.63530867855860873 0.76993423657211291 0.7876267447445594 0 0 0 1"/></transform>
        <sampler type="stratified"><integer name="sample_count" value="64"/></sampler>
        <film type="hdrfilm"><integer name="width" value="1024"/><integer name="height" value="1024"/><string name="pixel_format" value="rgb"/><rfilter type="tent"/></film>
    </sensor>
    <shape type="rectangle" id="wall_000_floor">
        <transform name="to_world"><matrix value="2.5 0 0 0 0 0 -1 1.5 0 2 0 0.5 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <texture type="linepattern" name="reflectance"><string name="spec" value='{"c": [0.0, 1.5, 0.5], "ea": [2.5, 0.0, 0.0], "eb": [0.0, 0.0, 2.0], "bg": 0.4, "layers": [{"kind": "checker", "n": [10, 8], "box": [-1.0, 1.0, -1.0, 1.0], "lo": 0.3, "hi": 0.55}, {"kind": "noise", "scale": [0.2, 0.05], "weight": [1.0, 0.5], "amp": 0.1, "seed": 7}], "material": "diffuse"}'/></texture>
            </bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_001_ceiling">
        <transform name="to_world"><matrix value="0 2.5 0 0 0 0 1 -1.3 2 0 0 0.5 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <texture type="linepattern" name="reflectance"><string name="spec" value='{"c": [0.0, -1.3, 0.5], "ea": [0.0, 0.0, 2.0], "eb": [2.5, 0.0, 0.0], "bg": 0.8, "layers": [{"kind": "noise", "scale": [0.4, 0.08], "weight": [1.0, 0.5], "amp": 0.06, "seed": 1}], "material": "diffuse"}'/></texture>
            </bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_002_+z">
        <transform name="to_world"><matrix value="0 2.5 0 0 1.3999999999999999 0 0 0.099999999999999978 0 0 -1 2.5 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <texture type="linepattern" name="reflectance"><string name="spec" value='{"c": [0.0, 0.09999999999999998, 2.5], "ea": [0.0, 1.4, 0.0], "eb": [2.5, 0.0, 0.0], "bg": 0.4, "layers": [{"kind": "noise", "scale": [0.4, 0.08], "weight": [1.0, 0.5], "amp": 0.2, "seed": 2}], "material": "diffuse"}'/></texture>
            </bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_003_-z">
        <transform name="to_world"><matrix value="2.5 0 0 0 0 1.3999999999999999 0 0.099999999999999978 0 0 1 -1.5 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <texture type="linepattern" name="reflectance"><string name="spec" value='{"c": [0.0, 0.09999999999999998, -1.5], "ea": [2.5, 0.0, 0.0], "eb": [0.0, 1.4, 0.0], "bg": 0.4, "layers": [{"kind": "noise", "scale": [0.4, 0.08], "weight": [1.0, 0.5], "amp": 0.2, "seed": 3}], "material": "diffuse"}'/></texture>
            </bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_004_+x">
        <transform name="to_world"><matrix value="0 0 -1 2.5 0 1.3999999999999999 0 0.099999999999999978 2 0 0 0.5 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <texture type="linepattern" name="reflectance"><string name="spec" value='{"c": [2.5, 0.09999999999999998, 0.5], "ea": [0.0, 0.0, 2.0], "eb": [0.0, 1.4, 0.0], "bg": 0.7, "layers": [{"kind": "noise", "scale": [0.4, 0.08], "weight": [1.0, 0.5], "amp": 0.2, "seed": 4}], "material": "diffuse"}'/></texture>
            </bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_005_-x">
        <transform name="to_world"><matrix value="0 0 1 -2.5 1.3999999999999999 0 0 0.099999999999999978 0 2 0 0.5 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <texture type="linepattern" name="reflectance"><string name="spec" value='{"c": [-2.5, 0.09999999999999998, 0.5], "ea": [0.0, 1.4, 0.0], "eb": [0.0, 0.0, 2.0], "bg": 0.7, "layers": [{"kind": "noise", "scale": [0.4, 0.08], "weight": [1.0, 0.5], "amp": 0.2, "seed": 5}], "material": "diffuse"}'/></texture>
            </bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_006_light0">
        <transform name="to_world"><matrix value="0 0.29999999999999999 0 -0.80000000000000004 0 0 1 -1.29 0.29999999999999999 0 0 0.29999999999999999 0 0 0 1"/></transform>
        <emitter type="area"><float name="radiance" value="45.0"/></emitter>
        <bsdf type="diffuse"><float name="reflectance" value="0.0"/></bsdf>
    </shape>
    <shape type="rectangle" id="wall_007_light1">
        <transform name="to_world"><matrix value="0 0.29999999999999999 0 0.90000000000000002 0 0 1 -1.29 0.29999999999999999 0 0 1.2 0 0 0 1"/></transform>
        <emitter type="area"><float name="radiance" value="45.0"/></emitter>
        <bsdf type="diffuse"><float name="reflectance" value="0.0"/></bsdf>
    </shape>
    <shape type="rectangle" id="wall_008_door1_2+_leaf">
        <transform name="to_world"><matrix value="0.46999999999999997 0 0 1.25 0 1.0600000000000001 0 0.43999999999999995 0 0 1 2.4950000000000001 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <texture type="linepattern" name="reflectance"><string name="spec" value='{"c": [1.25, 0.43999999999999995, 2.495], "ea": [0.47, 0.0, 0.0], "eb": [0.0, 1.06, 0.0], "bg": 0.2, "layers": [{"kind": "noise", "scale": [0.3, 0.02], "weight": [0.5, 1.0], "amp": 0.25, "seed": 201}], "material": "diffuse"}'/></texture>
            </bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_009_door1_2+_jambL+0">
        <transform name="to_world"><matrix value="0 0 1 0.80000000000000004 1.05 0 0 0.44999999999999996 0 0.012499999999999956 0 2.4874999999999998 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_010_door1_2+_jambL-0">
        <transform name="to_world"><matrix value="0 0 -1 0.69999999999999996 0 1.05 0 0.44999999999999996 0.012499999999999956 0 0 2.4874999999999998 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_011_door1_2+_jambL-2">
        <transform name="to_world"><matrix value="0 0.049999999999999989 0 0.75 1.05 0 0 0.44999999999999996 0 0 -1 2.4749999999999996 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_012_door1_2+_jambR+0">
        <transform name="to_world"><matrix value="0 0 1 1.8 1.05 0 0 0.44999999999999996 0 0.012499999999999956 0 2.4874999999999998 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_013_door1_2+_jambR-0">
        <transform name="to_world"><matrix value="0 0 -1 1.7 0 1.05 0 0.44999999999999996 0.012499999999999956 0 0 2.4874999999999998 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_014_door1_2+_jambR-2">
        <transform name="to_world"><matrix value="0 0.050000000000000044 0 1.75 1.05 0 0 0.44999999999999996 0 0 -1 2.4749999999999996 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_015_door1_2+_head+0">
        <transform name="to_world"><matrix value="0 0 1 1.8 0.049999999999999989 0 0 -0.65000000000000013 0 0.012499999999999956 0 2.4874999999999998 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_016_door1_2+_head-0">
        <transform name="to_world"><matrix value="0 0 -1 0.69999999999999996 0 0.049999999999999989 0 -0.65000000000000013 0.012499999999999956 0 0 2.4874999999999998 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_017_door1_2+_head+1">
        <transform name="to_world"><matrix value="0 0.55000000000000004 0 1.25 0 0 1 -0.60000000000000009 0.012499999999999956 0 0 2.4874999999999998 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_018_door1_2+_head-1">
        <transform name="to_world"><matrix value="0.55000000000000004 0 0 1.25 0 0 -1 -0.70000000000000018 0 0.012499999999999956 0 2.4874999999999998 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_019_door1_2+_head-2">
        <transform name="to_world"><matrix value="0 0.55000000000000004 0 1.25 0.049999999999999989 0 0 -0.65000000000000013 0 0 -1 2.4749999999999996 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_020_base2+1_0+0">
        <transform name="to_world"><matrix value="0 0 1 0.70000000000000018 0.060000000000000053 0 0 1.4399999999999999 0 0.0075000000000000622 0 2.4924999999999997 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_021_base2+1_0-0">
        <transform name="to_world"><matrix value="0 0 -1 -2.5 0 0.060000000000000053 0 1.4399999999999999 0.0075000000000000622 0 0 2.4924999999999997 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_022_base2+1_0-1">
        <transform name="to_world"><matrix value="1.6000000000000001 0 0 -0.89999999999999991 0 0 -1 1.3799999999999999 0 0.0075000000000000622 0 2.4924999999999997 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_023_base2+1_0-2">
        <transform name="to_world"><matrix value="0 1.6000000000000001 0 -0.89999999999999991 0.060000000000000053 0 0 1.4399999999999999 0 0 -1 2.4849999999999994 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_024_base2+1_1+0">
        <transform name="to_world"><matrix value="0 0 1 2.5 0.060000000000000053 0 0 1.4399999999999999 0 0.0075000000000000622 0 2.4924999999999997 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_025_base2+1_1-0">
        <transform name="to_world"><matrix value="0 0 -1 1.7999999999999998 0 0.060000000000000053 0 1.4399999999999999 0.0075000000000000622 0 0 2.4924999999999997 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_026_base2+1_1-1">
        <transform name="to_world"><matrix value="0.34999999999999998 0 0 2.1499999999999999 0 0 -1 1.3799999999999999 0 0.0075000000000000622 0 2.4924999999999997 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_027_base2+1_1-2">
        <transform name="to_world"><matrix value="0 0.34999999999999998 0 2.1499999999999999 0.060000000000000053 0 0 1.4399999999999999 0 0 -1 2.4849999999999994 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_028_base2-1_0+0">
        <transform name="to_world"><matrix value="0 0 1 2.5 0.060000000000000053 0 0 1.4399999999999999 0 0.0074999999999999512 0 -1.4925000000000002 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_029_base2-1_0-0">
        <transform name="to_world"><matrix value="0 0 -1 -2.5 0 0.060000000000000053 0 1.4399999999999999 0.0074999999999999512 0 0 -1.4925000000000002 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_030_base2-1_0-1">
        <transform name="to_world"><matrix value="2.5 0 0 0 0 0 -1 1.3799999999999999 0 0.0074999999999999512 0 -1.4925000000000002 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_031_base2-1_0+2">
        <transform name="to_world"><matrix value="2.5 0 0 0 0 0.060000000000000053 0 1.4399999999999999 0 0 1 -1.4850000000000003 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_032_base0+1_0-0">
        <transform name="to_world"><matrix value="0 0 -1 2.4849999999999994 0 0.060000000000000053 0 1.4399999999999999 1.9849999999999999 0 0 0.49999999999999989 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_033_base0+1_0-1">
        <transform name="to_world"><matrix value="0.0075000000000000622 0 0 2.4924999999999997 0 0 -1 1.3799999999999999 0 1.9849999999999999 0 0.49999999999999989 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_034_base0+1_0+2">
        <transform name="to_world"><matrix value="0.0075000000000000622 0 0 2.4924999999999997 0 0.060000000000000053 0 1.4399999999999999 0 0 1 2.4849999999999999 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_035_base0+1_0-2">
        <transform name="to_world"><matrix value="0 0.0075000000000000622 0 2.4924999999999997 0.060000000000000053 0 0 1.4399999999999999 0 0 -1 -1.4849999999999999 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_036_base0-1_0+0">
        <transform name="to_world"><matrix value="0 0 1 -2.4849999999999994 0.060000000000000053 0 0 1.4399999999999999 0 1.9849999999999999 0 0.49999999999999989 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_037_base0-1_0-1">
        <transform name="to_world"><matrix value="0.0075000000000000622 0 0 -2.4924999999999997 0 0 -1 1.3799999999999999 0 1.9849999999999999 0 0.49999999999999989 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_038_base0-1_0+2">
        <transform name="to_world"><matrix value="0.0075000000000000622 0 0 -2.4924999999999997 0 0.060000000000000053 0 1.4399999999999999 0 0 1 2.4849999999999999 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_039_base0-1_0-2">
        <transform name="to_world"><matrix value="0 0.0075000000000000622 0 -2.4924999999999997 0.060000000000000053 0 0 1.4399999999999999 0 0 -1 -1.4849999999999999 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse"><float name="reflectance" value="0.9"/></bsdf>
        </bsdf>
    </shape>
    <shape type="rectangle" id="wall_040_board">
        <transform name="to_world"><matrix value="0.43512081393867008 -0.018657585473199598 0.13917310096006544 -0.20000000000000001 0.023027820746895286 0.35950663251164655 1.3689421369766472e-18 -0.050000000000000003 -0.061152242387324654 0.0026221526359346838 0.99026806874157025 1.3 0 0 0 1"/></transform>
        <bsdf type="twosided">
            <bsdf type="diffuse">
                <texture type="linepattern" name="reflectance"><string name="spec" value='{"c": [-0.2, -0.05, 1.3], "ea": [0.4351208139386701, 0.023027820746895286, -0.061152242387324654], "eb": [-0.0186575854731996, 0.35950663251164655, 0.002622152635934684], "bg": 0.85, "layers": [{"kind": "checker", "n": [9, 7], "box": [-0.8181818181818181, 0.8181818181818181, -0.7777777777777779, 0.7777777777777779], "lo": 0.05, "hi": 0.85}], "material": "diffuse"}'/></texture>
            </bsdf>
        </bsdf>
    </shape>
</scene>
