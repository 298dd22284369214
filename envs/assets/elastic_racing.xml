<mujoco model="elastic_racing">
  <compiler angle="radian"/>
  <option timestep="0.0033333333333333335" integrator="implicitfast" cone="elliptic"/>
  <visual><global offwidth="640" offheight="480"/><quality shadowsize="0"/></visual>
  <default>
    <geom friction="1.0 0.005 0.0001" solref="0.01 1"/>
    <default class="tyre"><geom condim="3" contype="2" conaffinity="1" rgba="0.1 0.1 0.1 1"/></default>
    <default class="wall"><geom priority="1" friction="0.15 0.005 0.0001" rgba="0.8 0.3 0.2 1"/></default>
  </default>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.25 0.27 0.3" rgb2="0.3 0.32 0.35" width="256" height="256"/>
    <material name="grid" texture="grid" texrepeat="40 40"/>
  </asset>
  <worldbody>
    <light pos="6.75 24.75 60" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" pos="6.75 24.75 0" size="119.0 119.0 0.1" material="grid"/>
    <camera name="top" pos="6.75 24.75 51.4" xyaxes="1 0 0 0 1 0" fovy="60"/>
    <site name="start_line" type="box" pos="0.0000 0.0000 0.002" size="0.05 1.750 0.002" euler="0 0 0.00000" rgba="1 1 1 1"/>
    <geom name="wall0" class="wall" type="box" pos="11.00000 1.75000 0.175" size="11.07500 0.075 0.175" euler="0 0 0.000000"/>
    <geom name="wall1" class="wall" type="box" pos="11.00000 -1.75000 0.175" size="11.07500 0.075 0.175" euler="0 0 0.000000"/>
    <geom name="wall2" class="wall" type="box" pos="22.70720 1.81965 0.175" size="0.78562 0.075 0.175" euler="0 0 0.098175"/>
    <geom name="wall3" class="wall" type="box" pos="23.04861 -1.64672 0.175" size="1.12868 0.075 0.175" euler="0 0 0.098175"/>
    <geom name="wall4" class="wall" type="box" pos="24.09443 2.09559 0.175" size="0.78562 0.075 0.175" euler="0 0 0.294524"/>
    <geom name="wall5" class="wall" type="box" pos="25.10553 -1.23757 0.175" size="1.12868 0.075 0.175" euler="0 0 0.294524"/>
    <geom name="wall6" class="wall" type="box" pos="25.40117 2.63686 0.175" size="0.78562 0.075 0.175" euler="0 0 0.490874"/>
    <geom name="wall7" class="wall" type="box" pos="27.04311 -0.43500 0.175" size="1.12868 0.075 0.175" euler="0 0 0.490874"/>
    <geom name="wall8" class="wall" type="box" pos="26.57720 3.42266 0.175" size="0.78562 0.075 0.175" euler="0 0 0.687223"/>
    <geom name="wall9" class="wall" type="box" pos="28.78689 0.73015 0.175" size="1.12868 0.075 0.175" euler="0 0 0.687223"/>
    <geom name="wall10" class="wall" type="box" pos="27.57734 4.42280 0.175" size="0.78562 0.075 0.175" euler="0 0 0.883573"/>
    <geom name="wall11" class="wall" type="box" pos="30.26985 2.21311 0.175" size="1.12868 0.075 0.175" euler="0 0 0.883573"/>
    <geom name="wall12" class="wall" type="box" pos="28.36314 5.59883 0.175" size="0.78562 0.075 0.175" euler="0 0 1.079922"/>
    <geom name="wall13" class="wall" type="box" pos="31.43500 3.95689 0.175" size="1.12868 0.075 0.175" euler="0 0 1.079922"/>
    <geom name="wall14" class="wall" type="box" pos="28.90441 6.90557 0.175" size="0.78562 0.075 0.175" euler="0 0 1.276272"/>
    <geom name="wall15" class="wall" type="box" pos="32.23757 5.89447 0.175" size="1.12868 0.075 0.175" euler="0 0 1.276272"/>
    <geom name="wall16" class="wall" type="box" pos="29.18035 8.29280 0.175" size="0.78562 0.075 0.175" euler="0 0 1.472622"/>
    <geom name="wall17" class="wall" type="box" pos="32.64672 7.95139 0.175" size="1.12868 0.075 0.175" euler="0 0 1.472622"/>
    <geom name="wall18" class="wall" type="box" pos="29.25000 20.75000 0.175" size="11.82500 0.075 0.175" euler="0 0 1.570796"/>
    <geom name="wall19" class="wall" type="box" pos="32.75000 20.75000 0.175" size="11.82500 0.075 0.175" euler="0 0 1.570796"/>
    <geom name="wall20" class="wall" type="box" pos="29.21878 32.81702 0.175" size="0.39356 0.075 0.175" euler="0 0 1.668971"/>
    <geom name="wall21" class="wall" type="box" pos="32.68515 33.15843 0.175" size="0.73662 0.075 0.175" euler="0 0 1.668971"/>
    <geom name="wall22" class="wall" type="box" pos="29.09508 33.43888 0.175" size="0.39356 0.075 0.175" euler="0 0 1.865321"/>
    <geom name="wall23" class="wall" type="box" pos="32.42824 34.44999 0.175" size="0.73662 0.075 0.175" euler="0 0 1.865321"/>
    <geom name="wall24" class="wall" type="box" pos="28.85244 34.02466 0.175" size="0.39356 0.075 0.175" euler="0 0 2.061670"/>
    <geom name="wall25" class="wall" type="box" pos="31.92430 35.66661 0.175" size="0.73662 0.075 0.175" euler="0 0 2.061670"/>
    <geom name="wall26" class="wall" type="box" pos="28.50019 34.55185 0.175" size="0.39356 0.075 0.175" euler="0 0 2.258020"/>
    <geom name="wall27" class="wall" type="box" pos="31.19270 36.76153 0.175" size="0.73662 0.075 0.175" euler="0 0 2.258020"/>
    <geom name="wall28" class="wall" type="box" pos="28.05185 35.00019 0.175" size="0.39356 0.075 0.175" euler="0 0 2.454369"/>
    <geom name="wall29" class="wall" type="box" pos="30.26153 37.69270 0.175" size="0.73662 0.075 0.175" euler="0 0 2.454369"/>
    <geom name="wall30" class="wall" type="box" pos="27.52466 35.35244 0.175" size="0.39356 0.075 0.175" euler="0 0 2.650719"/>
    <geom name="wall31" class="wall" type="box" pos="29.16661 38.42430 0.175" size="0.73662 0.075 0.175" euler="0 0 2.650719"/>
    <geom name="wall32" class="wall" type="box" pos="26.93888 35.59508 0.175" size="0.39356 0.075 0.175" euler="0 0 2.847068"/>
    <geom name="wall33" class="wall" type="box" pos="27.94999 38.92824 0.175" size="0.73662 0.075 0.175" euler="0 0 2.847068"/>
    <geom name="wall34" class="wall" type="box" pos="26.31702 35.71878 0.175" size="0.39356 0.075 0.175" euler="0 0 3.043418"/>
    <geom name="wall35" class="wall" type="box" pos="26.65843 39.18515 0.175" size="0.73662 0.075 0.175" euler="0 0 3.043418"/>
    <geom name="wall36" class="wall" type="box" pos="23.50000 35.75000 0.175" size="2.57500 0.075 0.175" euler="0 0 -3.141593"/>
    <geom name="wall37" class="wall" type="box" pos="23.50000 39.25000 0.175" size="2.57500 0.075 0.175" euler="0 0 -3.141593"/>
    <geom name="wall38" class="wall" type="box" pos="20.43912 35.80524 0.175" size="0.63860 0.075 0.175" euler="0 0 3.043418"/>
    <geom name="wall39" class="wall" type="box" pos="20.78052 39.27162 0.175" size="0.29554 0.075 0.175" euler="0 0 3.043418"/>
    <geom name="wall40" class="wall" type="box" pos="19.33890 36.02409 0.175" size="0.63860 0.075 0.175" euler="0 0 2.847068"/>
    <geom name="wall41" class="wall" type="box" pos="20.35000 39.35725 0.175" size="0.29554 0.075 0.175" euler="0 0 2.847068"/>
    <geom name="wall42" class="wall" type="box" pos="18.30252 36.45337 0.175" size="0.63860 0.075 0.175" euler="0 0 2.650719"/>
    <geom name="wall43" class="wall" type="box" pos="19.94446 39.52523 0.175" size="0.29554 0.075 0.175" euler="0 0 2.650719"/>
    <geom name="wall44" class="wall" type="box" pos="17.36980 37.07659 0.175" size="0.63860 0.075 0.175" euler="0 0 2.454369"/>
    <geom name="wall45" class="wall" type="box" pos="19.57949 39.76910 0.175" size="0.29554 0.075 0.175" euler="0 0 2.454369"/>
    <geom name="wall46" class="wall" type="box" pos="16.57659 37.86980 0.175" size="0.63860 0.075 0.175" euler="0 0 2.258020"/>
    <geom name="wall47" class="wall" type="box" pos="19.26910 40.07949 0.175" size="0.29554 0.075 0.175" euler="0 0 2.258020"/>
    <geom name="wall48" class="wall" type="box" pos="15.95337 38.80252 0.175" size="0.63860 0.075 0.175" euler="0 0 2.061670"/>
    <geom name="wall49" class="wall" type="box" pos="19.02523 40.44446 0.175" size="0.29554 0.075 0.175" euler="0 0 2.061670"/>
    <geom name="wall50" class="wall" type="box" pos="15.52409 39.83890 0.175" size="0.63860 0.075 0.175" euler="0 0 1.865321"/>
    <geom name="wall51" class="wall" type="box" pos="18.85725 40.85000 0.175" size="0.29554 0.075 0.175" euler="0 0 1.865321"/>
    <geom name="wall52" class="wall" type="box" pos="15.30524 40.93912 0.175" size="0.63860 0.075 0.175" euler="0 0 1.668971"/>
    <geom name="wall53" class="wall" type="box" pos="18.77162 41.28052 0.175" size="0.29554 0.075 0.175" euler="0 0 1.668971"/>
    <geom name="wall54" class="wall" type="box" pos="15.25000 43.50000 0.175" size="2.07500 0.075 0.175" euler="0 0 1.570796"/>
    <geom name="wall55" class="wall" type="box" pos="18.75000 43.50000 0.175" size="2.07500 0.075 0.175" euler="0 0 1.570796"/>
    <geom name="wall56" class="wall" type="box" pos="15.22542 45.73390 0.175" size="0.31019 0.075 0.175" euler="0 0 1.675516"/>
    <geom name="wall57" class="wall" type="box" pos="18.68717 46.09775 0.175" size="0.67604 0.075 0.175" euler="0 0 1.675516"/>
    <geom name="wall58" class="wall" type="box" pos="15.12815 46.19148 0.175" size="0.31019 0.075 0.175" euler="0 0 1.884956"/>
    <geom name="wall59" class="wall" type="box" pos="18.43862 47.26711 0.175" size="0.67604 0.075 0.175" euler="0 0 1.884956"/>
    <geom name="wall60" class="wall" type="box" pos="14.93788 46.61884 0.175" size="0.31019 0.075 0.175" euler="0 0 2.094395"/>
    <geom name="wall61" class="wall" type="box" pos="17.95237 48.35925 0.175" size="0.67604 0.075 0.175" euler="0 0 2.094395"/>
    <geom name="wall62" class="wall" type="box" pos="14.66292 46.99730 0.175" size="0.31019 0.075 0.175" euler="0 0 2.303835"/>
    <geom name="wall63" class="wall" type="box" pos="17.24967 49.32642 0.175" size="0.67604 0.075 0.175" euler="0 0 2.303835"/>
    <geom name="wall64" class="wall" type="box" pos="14.31527 47.31032 0.175" size="0.31019 0.075 0.175" euler="0 0 2.513274"/>
    <geom name="wall65" class="wall" type="box" pos="16.36125 50.12636 0.175" size="0.67604 0.075 0.175" euler="0 0 2.513274"/>
    <geom name="wall66" class="wall" type="box" pos="13.91014 47.54422 0.175" size="0.31019 0.075 0.175" euler="0 0 2.722714"/>
    <geom name="wall67" class="wall" type="box" pos="15.32592 50.72411 0.175" size="0.67604 0.075 0.175" euler="0 0 2.722714"/>
    <geom name="wall68" class="wall" type="box" pos="13.46524 47.68878 0.175" size="0.31019 0.075 0.175" euler="0 0 2.932153"/>
    <geom name="wall69" class="wall" type="box" pos="14.18894 51.09354 0.175" size="0.67604 0.075 0.175" euler="0 0 2.932153"/>
    <geom name="wall70" class="wall" type="box" pos="13.00000 47.73767 0.175" size="0.31019 0.075 0.175" euler="0 0 3.141593"/>
    <geom name="wall71" class="wall" type="box" pos="13.00000 51.21850 0.175" size="0.67604 0.075 0.175" euler="0 0 3.141593"/>
    <geom name="wall72" class="wall" type="box" pos="12.53476 47.68878 0.175" size="0.31019 0.075 0.175" euler="0 0 -2.932153"/>
    <geom name="wall73" class="wall" type="box" pos="11.81106 51.09354 0.175" size="0.67604 0.075 0.175" euler="0 0 -2.932153"/>
    <geom name="wall74" class="wall" type="box" pos="12.08986 47.54422 0.175" size="0.31019 0.075 0.175" euler="0 0 -2.722714"/>
    <geom name="wall75" class="wall" type="box" pos="10.67408 50.72411 0.175" size="0.67604 0.075 0.175" euler="0 0 -2.722714"/>
    <geom name="wall76" class="wall" type="box" pos="11.68473 47.31032 0.175" size="0.31019 0.075 0.175" euler="0 0 -2.513274"/>
    <geom name="wall77" class="wall" type="box" pos="9.63875 50.12636 0.175" size="0.67604 0.075 0.175" euler="0 0 -2.513274"/>
    <geom name="wall78" class="wall" type="box" pos="11.33708 46.99730 0.175" size="0.31019 0.075 0.175" euler="0 0 -2.303835"/>
    <geom name="wall79" class="wall" type="box" pos="8.75033 49.32642 0.175" size="0.67604 0.075 0.175" euler="0 0 -2.303835"/>
    <geom name="wall80" class="wall" type="box" pos="11.06212 46.61884 0.175" size="0.31019 0.075 0.175" euler="0 0 -2.094395"/>
    <geom name="wall81" class="wall" type="box" pos="8.04763 48.35925 0.175" size="0.67604 0.075 0.175" euler="0 0 -2.094395"/>
    <geom name="wall82" class="wall" type="box" pos="10.87185 46.19148 0.175" size="0.31019 0.075 0.175" euler="0 0 -1.884956"/>
    <geom name="wall83" class="wall" type="box" pos="7.56138 47.26711 0.175" size="0.67604 0.075 0.175" euler="0 0 -1.884956"/>
    <geom name="wall84" class="wall" type="box" pos="10.77458 45.73390 0.175" size="0.31019 0.075 0.175" euler="0 0 -1.675516"/>
    <geom name="wall85" class="wall" type="box" pos="7.31283 46.09775 0.175" size="0.67604 0.075 0.175" euler="0 0 -1.675516"/>
    <geom name="wall86" class="wall" type="box" pos="10.75000 41.50000 0.175" size="4.07500 0.075 0.175" euler="0 0 -1.570796"/>
    <geom name="wall87" class="wall" type="box" pos="7.25000 41.50000 0.175" size="4.07500 0.075 0.175" euler="0 0 -1.570796"/>
    <geom name="wall88" class="wall" type="box" pos="10.67074 36.69525 0.175" size="0.88364 0.075 0.175" euler="0 0 -1.668971"/>
    <geom name="wall89" class="wall" type="box" pos="7.20437 37.03666 0.175" size="0.54058 0.075 0.175" euler="0 0 -1.668971"/>
    <geom name="wall90" class="wall" type="box" pos="10.35674 35.11668 0.175" size="0.88364 0.075 0.175" euler="0 0 -1.865321"/>
    <geom name="wall91" class="wall" type="box" pos="7.02358 36.12779 0.175" size="0.54058 0.075 0.175" euler="0 0 -1.865321"/>
    <geom name="wall92" class="wall" type="box" pos="9.74082 33.62970 0.175" size="0.88364 0.075 0.175" euler="0 0 -2.061670"/>
    <geom name="wall93" class="wall" type="box" pos="6.66895 35.27165 0.175" size="0.54058 0.075 0.175" euler="0 0 -2.061670"/>
    <geom name="wall94" class="wall" type="box" pos="8.84663 32.29146 0.175" size="0.88364 0.075 0.175" euler="0 0 -2.258020"/>
    <geom name="wall95" class="wall" type="box" pos="6.15412 34.50114 0.175" size="0.54058 0.075 0.175" euler="0 0 -2.258020"/>
    <geom name="wall96" class="wall" type="box" pos="7.70854 31.15337 0.175" size="0.88364 0.075 0.175" euler="0 0 -2.454369"/>
    <geom name="wall97" class="wall" type="box" pos="5.49886 33.84588 0.175" size="0.54058 0.075 0.175" euler="0 0 -2.454369"/>
    <geom name="wall98" class="wall" type="box" pos="6.37030 30.25918 0.175" size="0.88364 0.075 0.175" euler="0 0 -2.650719"/>
    <geom name="wall99" class="wall" type="box" pos="4.72835 33.33105 0.175" size="0.54058 0.075 0.175" euler="0 0 -2.650719"/>
    <geom name="wall100" class="wall" type="box" pos="4.88332 29.64326 0.175" size="0.88364 0.075 0.175" euler="0 0 -2.847068"/>
    <geom name="wall101" class="wall" type="box" pos="3.87221 32.97642 0.175" size="0.54058 0.075 0.175" euler="0 0 -2.847068"/>
    <geom name="wall102" class="wall" type="box" pos="3.30475 29.32926 0.175" size="0.88364 0.075 0.175" euler="0 0 -3.043418"/>
    <geom name="wall103" class="wall" type="box" pos="2.96334 32.79563 0.175" size="0.54058 0.075 0.175" euler="0 0 -3.043418"/>
    <geom name="wall104" class="wall" type="box" pos="-0.50000 29.25000 0.175" size="3.07500 0.075 0.175" euler="0 0 3.141593"/>
    <geom name="wall105" class="wall" type="box" pos="-0.50000 32.75000 0.175" size="3.07500 0.075 0.175" euler="0 0 3.141593"/>
    <geom name="wall106" class="wall" type="box" pos="-4.69493 29.13231 0.175" size="1.27571 0.075 0.175" euler="0 0 -3.043418"/>
    <geom name="wall107" class="wall" type="box" pos="-5.03634 32.59868 0.175" size="1.61877 0.075 0.175" euler="0 0 -3.043418"/>
    <geom name="wall108" class="wall" type="box" pos="-7.03886 28.66607 0.175" size="1.27571 0.075 0.175" euler="0 0 -2.847068"/>
    <geom name="wall109" class="wall" type="box" pos="-8.04997 31.99924 0.175" size="1.61877 0.075 0.175" euler="0 0 -2.847068"/>
    <geom name="wall110" class="wall" type="box" pos="-9.24680 27.75151 0.175" size="1.27571 0.075 0.175" euler="0 0 -2.650719"/>
    <geom name="wall111" class="wall" type="box" pos="-10.88875 30.82337 0.175" size="1.61877 0.075 0.175" euler="0 0 -2.650719"/>
    <geom name="wall112" class="wall" type="box" pos="-11.23390 26.42378 0.175" size="1.27571 0.075 0.175" euler="0 0 -2.454369"/>
    <geom name="wall113" class="wall" type="box" pos="-13.44358 29.11629 0.175" size="1.61877 0.075 0.175" euler="0 0 -2.454369"/>
    <geom name="wall114" class="wall" type="box" pos="-12.92378 24.73390 0.175" size="1.27571 0.075 0.175" euler="0 0 -2.258020"/>
    <geom name="wall115" class="wall" type="box" pos="-15.61629 26.94358 0.175" size="1.61877 0.075 0.175" euler="0 0 -2.258020"/>
    <geom name="wall116" class="wall" type="box" pos="-14.25151 22.74680 0.175" size="1.27571 0.075 0.175" euler="0 0 -2.061670"/>
    <geom name="wall117" class="wall" type="box" pos="-17.32337 24.38875 0.175" size="1.61877 0.075 0.175" euler="0 0 -2.061670"/>
    <geom name="wall118" class="wall" type="box" pos="-15.16607 20.53886 0.175" size="1.27571 0.075 0.175" euler="0 0 -1.865321"/>
    <geom name="wall119" class="wall" type="box" pos="-18.49924 21.54997 0.175" size="1.61877 0.075 0.175" euler="0 0 -1.865321"/>
    <geom name="wall120" class="wall" type="box" pos="-15.63231 18.19493 0.175" size="1.27571 0.075 0.175" euler="0 0 -1.668971"/>
    <geom name="wall121" class="wall" type="box" pos="-19.09868 18.53634 0.175" size="1.61877 0.075 0.175" euler="0 0 -1.668971"/>
    <geom name="wall122" class="wall" type="box" pos="-15.75000 12.00000 0.175" size="5.07500 0.075 0.175" euler="0 0 -1.570796"/>
    <geom name="wall123" class="wall" type="box" pos="-19.25000 12.00000 0.175" size="5.07500 0.075 0.175" euler="0 0 -1.570796"/>
    <geom name="wall124" class="wall" type="box" pos="-15.69956 6.48789 0.175" size="0.58959 0.075 0.175" euler="0 0 -1.472622"/>
    <geom name="wall125" class="wall" type="box" pos="-19.16594 6.14648 0.175" size="0.93265 0.075 0.175" euler="0 0 -1.472622"/>
    <geom name="wall126" class="wall" type="box" pos="-15.49975 5.48334 0.175" size="0.58959 0.075 0.175" euler="0 0 -1.276272"/>
    <geom name="wall127" class="wall" type="box" pos="-18.83291 4.47224 0.175" size="0.93265 0.075 0.175" euler="0 0 -1.276272"/>
    <geom name="wall128" class="wall" type="box" pos="-15.10779 4.53708 0.175" size="0.58959 0.075 0.175" euler="0 0 -1.079922"/>
    <geom name="wall129" class="wall" type="box" pos="-18.17965 2.89514 0.175" size="0.93265 0.075 0.175" euler="0 0 -1.079922"/>
    <geom name="wall130" class="wall" type="box" pos="-14.53876 3.68547 0.175" size="0.58959 0.075 0.175" euler="0 0 -0.883573"/>
    <geom name="wall131" class="wall" type="box" pos="-17.23127 1.47579 0.175" size="0.93265 0.075 0.175" euler="0 0 -0.883573"/>
    <geom name="wall132" class="wall" type="box" pos="-13.81453 2.96124 0.175" size="0.58959 0.075 0.175" euler="0 0 -0.687223"/>
    <geom name="wall133" class="wall" type="box" pos="-16.02421 0.26873 0.175" size="0.93265 0.075 0.175" euler="0 0 -0.687223"/>
    <geom name="wall134" class="wall" type="box" pos="-12.96292 2.39221 0.175" size="0.58959 0.075 0.175" euler="0 0 -0.490874"/>
    <geom name="wall135" class="wall" type="box" pos="-14.60486 -0.67965 0.175" size="0.93265 0.075 0.175" euler="0 0 -0.490874"/>
    <geom name="wall136" class="wall" type="box" pos="-12.01666 2.00025 0.175" size="0.58959 0.075 0.175" euler="0 0 -0.294524"/>
    <geom name="wall137" class="wall" type="box" pos="-13.02776 -1.33291 0.175" size="0.93265 0.075 0.175" euler="0 0 -0.294524"/>
    <geom name="wall138" class="wall" type="box" pos="-11.01211 1.80044 0.175" size="0.58959 0.075 0.175" euler="0 0 -0.098175"/>
    <geom name="wall139" class="wall" type="box" pos="-11.35352 -1.66594 0.175" size="0.93265 0.075 0.175" euler="0 0 -0.098175"/>
    <geom name="wall140" class="wall" type="box" pos="-5.25000 1.75000 0.175" size="5.32500 0.075 0.175" euler="0 0 0.000000"/>
    <geom name="wall141" class="wall" type="box" pos="-5.25000 -1.75000 0.175" size="5.32500 0.075 0.175" euler="0 0 0.000000"/>
    <body name="car" pos="0.0000 0.0000 0.1500" euler="0 0 0.000000">
      <freejoint name="car_root"/>
      <camera name="chase" pos="-2.5 0 1.2" xyaxes="0 -1 0 0.35 0 1" mode="track"/>
      <geom name="chassis" type="box" size="0.4 0.18 0.05" mass="10.0" contype="2" conaffinity="1" rgba="0.1 0.4 0.9 1"/>
      <site name="imu" pos="0 0 0" size="0.01"/>
      <site name="lidar0" pos="0.25 0 0.130" size="0.01" zaxis="0.000000 -1.000000 0" group="4"/>
      <site name="lidar1" pos="0.25 0 0.130" size="0.01" zaxis="0.173648 -0.984808 0" group="4"/>
      <site name="lidar2" pos="0.25 0 0.130" size="0.01" zaxis="0.342020 -0.939693 0" group="4"/>
      <site name="lidar3" pos="0.25 0 0.130" size="0.01" zaxis="0.500000 -0.866025 0" group="4"/>
      <site name="lidar4" pos="0.25 0 0.130" size="0.01" zaxis="0.642788 -0.766044 0" group="4"/>
      <site name="lidar5" pos="0.25 0 0.130" size="0.01" zaxis="0.766044 -0.642788 0" group="4"/>
      <site name="lidar6" pos="0.25 0 0.130" size="0.01" zaxis="0.866025 -0.500000 0" group="4"/>
      <site name="lidar7" pos="0.25 0 0.130" size="0.01" zaxis="0.939693 -0.342020 0" group="4"/>
      <site name="lidar8" pos="0.25 0 0.130" size="0.01" zaxis="0.984808 -0.173648 0" group="4"/>
      <site name="lidar9" pos="0.25 0 0.130" size="0.01" zaxis="1.000000 0.000000 0" group="4"/>
      <site name="lidar10" pos="0.25 0 0.130" size="0.01" zaxis="0.984808 0.173648 0" group="4"/>
      <site name="lidar11" pos="0.25 0 0.130" size="0.01" zaxis="0.939693 0.342020 0" group="4"/>
      <site name="lidar12" pos="0.25 0 0.130" size="0.01" zaxis="0.866025 0.500000 0" group="4"/>
      <site name="lidar13" pos="0.25 0 0.130" size="0.01" zaxis="0.766044 0.642788 0" group="4"/>
      <site name="lidar14" pos="0.25 0 0.130" size="0.01" zaxis="0.642788 0.766044 0" group="4"/>
      <site name="lidar15" pos="0.25 0 0.130" size="0.01" zaxis="0.500000 0.866025 0" group="4"/>
      <site name="lidar16" pos="0.25 0 0.130" size="0.01" zaxis="0.342020 0.939693 0" group="4"/>
      <site name="lidar17" pos="0.25 0 0.130" size="0.01" zaxis="0.173648 0.984808 0" group="4"/>
      <site name="lidar18" pos="0.25 0 0.130" size="0.01" zaxis="0.000000 1.000000 0" group="4"/>
      <body name="fl_knuckle" pos="0.3 0.24 -0.0500"><joint name="fl_steer" type="hinge" axis="0 0 1" range="-0.45 0.45" damping="0.5" armature="0.01"/><geom type="sphere" size="0.02" mass="0.1" contype="0" conaffinity="0" group="3"/><body name="fl_wheel" pos="0 0 0"><joint name="fl_spin" type="hinge" axis="0 1 0" damping="0.002"/><geom name="fl_tyre" class="tyre" type="sphere" size="0.1" mass="0.5"/></body></body><body name="fr_knuckle" pos="0.3 -0.24 -0.0500"><joint name="fr_steer" type="hinge" axis="0 0 1" range="-0.45 0.45" damping="0.5" armature="0.01"/><geom type="sphere" size="0.02" mass="0.1" contype="0" conaffinity="0" group="3"/><body name="fr_wheel" pos="0 0 0"><joint name="fr_spin" type="hinge" axis="0 1 0" damping="0.002"/><geom name="fr_tyre" class="tyre" type="sphere" size="0.1" mass="0.5"/></body></body><body name="rl_wheel" pos="-0.3 0.24 -0.0500"><joint name="rl_spin" type="hinge" axis="0 1 0" damping="0.002"/><geom name="rl_tyre" class="tyre" type="sphere" size="0.1" mass="0.5"/></body><body name="rr_wheel" pos="-0.3 -0.24 -0.0500"><joint name="rr_spin" type="hinge" axis="0 1 0" damping="0.002"/><geom name="rr_tyre" class="tyre" type="sphere" size="0.1" mass="0.5"/></body>
    </body>
  </worldbody>
  <actuator>
    <position name="steer_fl" joint="fl_steer" kp="40" kv="1" ctrlrange="-0.45 0.45"/>
    <position name="steer_fr" joint="fr_steer" kp="40" kv="1" ctrlrange="-0.45 0.45"/>
    <general name="drive_rl" joint="rl_spin" gaintype="affine" gainprm="1.6 0 -0.014545" ctrlrange="0 1"/>
    <general name="drive_rr" joint="rr_spin" gaintype="affine" gainprm="1.6 0 -0.014545" ctrlrange="0 1"/>
    <general name="brake_fl" joint="fl_spin" gaintype="affine" gainprm="0 0 -0.06" ctrlrange="0 1"/>
    <general name="brake_fr" joint="fr_spin" gaintype="affine" gainprm="0 0 -0.06" ctrlrange="0 1"/>
    <general name="brake_rl" joint="rl_spin" gaintype="affine" gainprm="0 0 -0.06" ctrlrange="0 1"/>
    <general name="brake_rr" joint="rr_spin" gaintype="affine" gainprm="0 0 -0.06" ctrlrange="0 1"/>
  </actuator>
  <sensor>
    <velocimeter name="velocity" site="imu"/>
    <gyro name="gyro" site="imu"/>
    <rangefinder name="lidar0" site="lidar0" cutoff="20.0"/>
    <rangefinder name="lidar1" site="lidar1" cutoff="20.0"/>
    <rangefinder name="lidar2" site="lidar2" cutoff="20.0"/>
    <rangefinder name="lidar3" site="lidar3" cutoff="20.0"/>
    <rangefinder name="lidar4" site="lidar4" cutoff="20.0"/>
    <rangefinder name="lidar5" site="lidar5" cutoff="20.0"/>
    <rangefinder name="lidar6" site="lidar6" cutoff="20.0"/>
    <rangefinder name="lidar7" site="lidar7" cutoff="20.0"/>
    <rangefinder name="lidar8" site="lidar8" cutoff="20.0"/>
    <rangefinder name="lidar9" site="lidar9" cutoff="20.0"/>
    <rangefinder name="lidar10" site="lidar10" cutoff="20.0"/>
    <rangefinder name="lidar11" site="lidar11" cutoff="20.0"/>
    <rangefinder name="lidar12" site="lidar12" cutoff="20.0"/>
    <rangefinder name="lidar13" site="lidar13" cutoff="20.0"/>
    <rangefinder name="lidar14" site="lidar14" cutoff="20.0"/>
    <rangefinder name="lidar15" site="lidar15" cutoff="20.0"/>
    <rangefinder name="lidar16" site="lidar16" cutoff="20.0"/>
    <rangefinder name="lidar17" site="lidar17" cutoff="20.0"/>
    <rangefinder name="lidar18" site="lidar18" cutoff="20.0"/>
  </sensor>
</mujoco>
