// Decodes every stride_lcm message that the C++ side encoded, with the classes from the
// lcm-spy jar, checks the fingerprint, re-encodes it and prints every field by reflection.
// usage: java LcmDecodeCheck DIR TYPE...   (reads DIR/TYPE.bin, writes DIR/TYPE.java.bin)
import java.io.*;
import java.lang.reflect.*;
import java.nio.file.*;

public class LcmDecodeCheck {
  static void dump(StringBuilder sb, Object v) {
    if (v == null) { sb.append("null"); return; }
    if (v.getClass().isArray()) {
      sb.append('[');
      int n = Array.getLength(v);
      for (int i = 0; i < n; ++i) { if (i > 0) sb.append(','); dump(sb, Array.get(v, i)); }
      sb.append(']');
    } else {
      sb.append(v.toString());
    }
  }

  public static void main(String[] args) throws Exception {
    Path dir = Paths.get(args[0]);
    for (int a = 1; a < args.length; ++a) {
      String type = args[a];
      byte[] bytes = Files.readAllBytes(dir.resolve(type + ".bin"));
      Class<?> cls = Class.forName("stride_lcm." + type);
      Object msg = cls.getConstructor(byte[].class).newInstance((Object) bytes);  // checks the fingerprint
      long fp = cls.getField("LCM_FINGERPRINT").getLong(null);
      ByteArrayOutputStream bos = new ByteArrayOutputStream();
      DataOutputStream out = new DataOutputStream(bos);
      cls.getMethod("encode", DataOutput.class).invoke(msg, out);
      Files.write(dir.resolve(type + ".java.bin"), bos.toByteArray());
      StringBuilder sb = new StringBuilder();
      sb.append(type).append(" fingerprint=").append(Long.toUnsignedString(fp, 16));
      for (Field f : cls.getFields()) {
        if (Modifier.isStatic(f.getModifiers())) continue;
        sb.append(' ').append(f.getName()).append('=');
        dump(sb, f.get(msg));
      }
      System.out.println(sb);
    }
  }
}
